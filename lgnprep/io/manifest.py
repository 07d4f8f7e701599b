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
from lgnprep.io.safety import inside, is_regular_file, quote, read_yaml
from lgnprep.io.shards import check_shard, open_shard

SCHEMA_VERSION = 1


def load(path):
    path = Path(path)
    if not path.exists():
        return {"schema_version": SCHEMA_VERSION, "lgnprep_version": __version__, "inputs": {}, "outputs": {}}
    data = read_yaml(path, "manifest") or {}
    if not isinstance(data, dict):
        raise LgnprepError(f"{path}: expected a mapping (schema_version, inputs, outputs), got {type(data).__name__}")
    data.setdefault("inputs", {})
    data.setdefault("outputs", {})
    for key in ("inputs", "outputs"):
        if not isinstance(data[key], dict):
            raise LgnprepError(f"{path}: key {key!r}: expected a mapping of names, got {type(data[key]).__name__}")
    for stage, files in data["outputs"].items():
        if not isinstance(files, list) or not all(isinstance(e, dict) and isinstance(e.get("path"), str)
                                                  and isinstance(e.get("sha256"), str) for e in files):
            raise LgnprepError(f"{path}: outputs.{quote(stage)[1:-1]}: expected a list of {{path, sha256, bytes}}")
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

    try:
        check_shard(path)
    except ShardError as error:
        return f"; {str(error).removeprefix(f'{path}: ')}"
    return ""


def _layout(path):
    """For an unchanged shard, why its layout is refused (:func:`lgnprep.io.shards.check_layout`:
    its sha256 covers this file, not data it would take from elsewhere), or None."""
    try:
        with open_shard(path):
            return None
    except ShardError as error:
        return str(error).removeprefix(f"{path}: ")


def entries(manifest_path):
    """``(stage or "input NAME", entry, path)`` of every file the manifest hashes: each output,
    and each input with a path and a sha256."""
    manifest_path = Path(manifest_path)
    data = load(manifest_path)
    root = manifest_path.parent
    found = [(stage, e, root / e["path"]) for stage, files in data["outputs"].items() for e in files]
    for name, value in data["inputs"].items():
        for entry in value if isinstance(value, list) else [value]:
            if isinstance(entry, dict) and isinstance(entry.get("path"), str) and "sha256" in entry:
                path = Path(entry["path"])
                found.append((f"input {name}", entry, path if path.is_absolute() else root / path))
    return found


#: Where a manifest's files may lie besides its own folder: lgnprep's package (the shipped rules).
PACKAGE_ROOT = Path(__file__).resolve().parents[1]


#: The longest path and path component a manifest entry may name (Linux's PATH_MAX, NAME_MAX).
MAX_PATH, MAX_COMPONENT = 4096, 255


def _unusable(text):
    """Why a manifest's path text names no file this system can open (a NUL byte, too long), or
    None."""
    if "\0" in text:
        return "holds a NUL byte"
    if len(text.encode(errors="surrogateescape")) > MAX_PATH:
        return f"is {len(text):,} characters long (at most {MAX_PATH:,})"
    if any(len(part.encode(errors="surrogateescape")) > MAX_COMPONENT for part in text.split("/")):
        return f"has a component longer than {MAX_COMPONENT} bytes"
    return None


def _refusal(stage, entry, path, root):
    """Why ``path`` (``entry``'s) is not hashed (an unusable path, outside the manifest's folder
    and the package, or not a regular file), or None."""
    unusable = _unusable(entry["path"])
    if unusable:
        return f"{stage}: path {quote(entry['path'])} {unusable}: not checked (refused)"
    if not (inside(root, path) or (stage.startswith("input") and inside(PACKAGE_ROOT, path))):
        return f"{stage}: {path} lies outside the manifest's folder {root}: not checked (refused)"
    if path.exists() and not is_regular_file(path):
        return f"{stage}: {path} is not a regular file: not checked (refused)"
    return None


def verify(manifest_path):
    """``(checked, problems)``: every output file re-hashed; inputs with a path and sha256 too.
    Only regular files inside the manifest's folder (and, for inputs, lgnprep's package) are
    read: a path elsewhere, a device or a FIFO is a problem, never opened."""
    manifest_path = Path(manifest_path)
    if not manifest_path.exists():
        raise LgnprepError(f"{manifest_path}: no such manifest")
    root = manifest_path.parent
    checked, problems = 0, []
    for stage, entry, path in entries(manifest_path):
        checked += 1
        refusal = _refusal(stage, entry, path, root)
        recorded = entry.get("bytes")
        if refusal:
            problems.append(refusal)
        elif not path.exists():
            problems.append(f"{stage}: {path} is missing")
        elif type(recorded) is int and path.stat().st_size != recorded:
            # before hashing: a file far larger than recorded would be read in full for nothing
            problems.append(f"{stage}: {path} changed ({path.stat().st_size:,} bytes, the manifest records "
                            f"{recorded:,}; not hashed)" + _damage(path))
        elif sha256_file(path) != entry["sha256"]:
            problems.append(f"{stage}: {path} changed (sha256 differs from the manifest)" + _damage(path))
        elif path.suffix == ".h5":
            problems.extend(f"{stage}: {path}: {problem}" for problem in [_layout(path)] if problem)
    return checked, problems
