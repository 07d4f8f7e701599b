"""``data_manifest.yaml``: every input asset and output of a run, with provenance and checksums.

```yaml
schema_version: 1
lgnprep_version: 0.1.0
inputs:
  body: {model: anny, version: 0.6.2, topology: anny-full, phenotype: {...}}
  rules: {path: ..., sha256: ...}
  garments: [{id, category, source, licence, path, sha256}, ...]
outputs:
  <stage>: [{path, sha256, bytes}, ...]     # paths relative to the manifest's folder
```
Stages record their outputs with :func:`record`; ``lgnprep manifest verify`` re-hashes every
listed file and reports anything missing or changed.
"""

from pathlib import Path

import yaml

from lgnprep import __version__
from lgnprep.errors import LgnprepError, ShardError
from lgnprep.io.checksum import sha256_file
from lgnprep.io.atomic import atomic_path

SCHEMA_VERSION = 1


def load(path):
    path = Path(path)
    if not path.exists():
        return {"schema_version": SCHEMA_VERSION, "lgnprep_version": __version__, "inputs": {}, "outputs": {}}
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as error:
        raise LgnprepError(f"{path}: not valid YAML ({error})")
    data.setdefault("inputs", {})
    data.setdefault("outputs", {})
    return data


def save(path, data):
    with atomic_path(path) as tmp:
        Path(tmp).write_text(yaml.safe_dump(data, sort_keys=False))


def file_entry(path, root):
    path = Path(path)
    return {"path": str(path.relative_to(root)), "sha256": sha256_file(path), "bytes": path.stat().st_size}


def _relative_input(entry, root):
    """An input entry's path, relative to the manifest's folder when it lies inside it (so the
    manifest verifies from anywhere, whatever the working directory was)."""
    if not (isinstance(entry, dict) and "path" in entry):
        return entry
    path = Path(entry["path"]).resolve()
    try:
        return dict(entry, path=str(path.relative_to(root.resolve())))
    except ValueError:
        return dict(entry, path=str(path))


def record(manifest_path, stage, files, inputs=None):
    """Replace ``stage``'s outputs with ``files`` (and merge ``inputs``) in the manifest.

    Paths are filesystem paths (relative ones to the working directory); the manifest stores
    them relative to its own folder where they lie inside it.
    """
    manifest_path = Path(manifest_path)
    root = manifest_path.parent
    data = load(manifest_path)
    data["outputs"][stage] = [file_entry(Path(f).resolve(), root.resolve()) for f in sorted(map(Path, files))]
    for name, value in (inputs or {}).items():
        data["inputs"][name] = ([_relative_input(e, root) for e in value] if isinstance(value, list)
                                else _relative_input(value, root))
    save(manifest_path, data)
    return data


def _damage(path):
    """For a changed shard, which dataset fails its checksum (empty if every one holds)."""
    if path.suffix != ".h5":
        return ""
    from lgnprep.io.shards import check_shard

    try:
        check_shard(path)
    except ShardError as error:
        return f"; {str(error).removeprefix(f'{path}: ')}"
    return ""


def entries(manifest_path):
    """``(stage or "input NAME", entry, path)`` of every file the manifest hashes: each output,
    and each input with a path and a sha256."""
    manifest_path = Path(manifest_path)
    data = load(manifest_path)
    root = manifest_path.parent
    found = [(stage, e, root / e["path"]) for stage, files in data["outputs"].items() for e in files]
    for name, value in data["inputs"].items():
        for entry in value if isinstance(value, list) else [value]:
            if isinstance(entry, dict) and "path" in entry and "sha256" in entry:
                path = Path(entry["path"])
                found.append((f"input {name}", entry, path if path.is_absolute() else root / path))
    return found


def verify(manifest_path):
    """``(checked, problems)``: every output file re-hashed; inputs with a path and sha256 too."""
    manifest_path = Path(manifest_path)
    if not manifest_path.exists():
        raise LgnprepError(f"{manifest_path}: no such manifest")
    checked, problems = 0, []
    for stage, entry, path in entries(manifest_path):
        checked += 1
        if not path.exists():
            problems.append(f"{stage}: {path} is missing")
        elif sha256_file(path) != entry["sha256"]:
            problems.append(f"{stage}: {path} changed (sha256 differs from the manifest)" + _damage(path))
    return checked, problems
