"""HDF5 shards: writing (atomically, one writer per file, a checksum on every dataset), checking
and reading. Field shards and view shards share this format; their datasets are declared by
their stages (:mod:`lgnprep.fields.stage`, :mod:`lgnprep.render.stage`). Schema:
``docs/shards.md``.

Every non-empty dataset is chunked and carries HDF5's Fletcher-32 checksum per chunk, so a
damaged byte is an error when it is read, never a silent wrong value: :func:`check_shard` reads
every dataset and names the first damaged one.
"""

import hashlib
import io
import json
from pathlib import Path

import h5py
import hdf5plugin  # registers the Zstandard filter with HDF5 (readers need it too: docs/shards.md)
import numpy as np

from lgnprep import __version__, conventions
from lgnprep.errors import LgnprepError, ShardError
from lgnprep.io.atomic import atomic_path

#: 3: indicator masks sampled along the ray, without specks (2: at the midpoint of the layer's
#: front and back); 2: rows of the sample groups in a seeded shuffled order, Zstandard
#: compression (1: rows in sampling order, gzip). A shard of another version is not complete
#: (it is written again).
SCHEMA_VERSION = 3
#: Compression of every dataset: Zstandard level 3, as small as gzip-4 and 3-4x faster to read
#: and write (measured in bench/shard_codecs.py; docs/shards.md).
COMPRESSION = "zstd"
#: Codecs ``write_shard`` knows (the others for the codec bench).
CODECS = {
    "zstd": lambda: dict(hdf5plugin.Zstd(clevel=3)),
    "gzip": lambda: {"compression": "gzip", "compression_opts": 4},
    "lzf": lambda: {"compression": "lzf"},
    "lz4": lambda: dict(hdf5plugin.LZ4()),
    "none": lambda: {},
}
#: Errors h5py raises on a damaged file (bad checksum, broken compression, broken metadata).
READ_ERRORS = (OSError, KeyError, ValueError, RuntimeError)


def shard_name(index, count, prefix="fields"):
    return f"{prefix}-{index:05d}-of-{count:05d}.h5"


#: Rows per chunk of the sample datasets: a training item's slice of a few thousand rows
#: decompresses one or two chunks, not the whole outfit.
ROW_CHUNK = 4096


def _chunks(data):
    if data.ndim >= 3:  # images: one view per chunk
        return (1,) + data.shape[1:]
    return (min(len(data), ROW_CHUNK),) + data.shape[1:]


def _create(group, name, data, compression=COMPRESSION):
    """One dataset: chunked, byte-shuffled (multi-byte types), compressed, Fletcher-32 (an empty
    one stores no bytes)."""
    if data.size == 0:
        return group.create_dataset(name, data=data)
    if compression not in CODECS:
        raise LgnprepError(f"unknown shard compression {compression!r} (known: {', '.join(CODECS)})")
    return group.create_dataset(name, data=data, chunks=_chunks(data), shuffle=data.dtype.itemsize > 1,
                                fletcher32=True, **CODECS[compression]())


def write_shard(path, results, root_attrs, datasets, prefix="", compression=COMPRESSION):
    """Write outfits' arrays to ``path`` via a temporary file renamed when complete.

    Each result holds ``meta`` (the outfit.json), ``seed``, ``layer_names``,
    ``layer_categories`` and one array per name in ``datasets``, stored under
    ``/outfits/<id>/<prefix><name>``. The file is built in memory and written by Python, so a
    full disk is an ``OSError`` naming the file (HDF5's own writer crashes the process there).
    """
    buffer = io.BytesIO()
    with h5py.File(buffer, "w", track_order=True) as handle:
        for key, value in root_attrs.items():
            handle.attrs[key] = value
        group = handle.create_group("outfits")
        for result in results:
            meta = result["meta"]
            outfit = group.create_group(meta["id"])
            for name in datasets:
                _create(outfit, prefix + name, np.asarray(result[name]), compression)
            outfit.attrs["layer_names"] = json.dumps(result["layer_names"])
            outfit.attrs["layer_categories"] = json.dumps(result["layer_categories"])
            outfit.attrs["covers"] = json.dumps(meta["covers"])
            outfit.attrs["pose"] = meta["pose"]
            outfit.attrs["seed"] = int(result["seed"])
            outfit.attrs["outfit_json"] = json.dumps(meta)
        handle.attrs["outfit_count"] = len(results)
        handle.attrs["complete"] = True
        handle.attrs[DIGEST] = attributes_digest(handle)
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        handle.write(buffer.getbuffer())
    return Path(path)


#: The root attribute holding :func:`attributes_digest`.
DIGEST = "attributes_sha256"


def _attribute_bytes(value):
    if isinstance(value, bytes):
        return value
    if isinstance(value, np.ndarray):
        return value.dtype.str.encode() + repr(value.shape).encode() + value.tobytes()
    if isinstance(value, np.generic):
        return value.dtype.str.encode() + value.tobytes()
    return f"{type(value).__name__}:{value}".encode()


def attributes_digest(handle):
    """sha256 over every attribute of every object of an open shard (names, types and values,
    in sorted order), the digest's own attribute left out: Fletcher-32 guards the datasets,
    this guards the metadata (categories, covers, the outfit.json) a reader trusts."""
    digest = hashlib.sha256()
    objects = [("/", handle)]
    handle.visititems(lambda name, item: objects.append((name, item)))
    for name, item in sorted(objects, key=lambda pair: pair[0]):
        for key in sorted(item.attrs.keys()):
            if name == "/" and key == DIGEST:
                continue
            digest.update(f"{name}\0{key}\0".encode())
            digest.update(_attribute_bytes(item.attrs[key]))
            digest.update(b"\0")
    return digest.hexdigest()


def _version_tuple(text):
    try:
        return tuple(int(part) for part in str(text).split("."))
    except ValueError:
        return None


#: Shard stage -> (its shards' name in messages, the command that writes them).
STAGE_COMMANDS = {"fields": ("field ", "lgnprep sample-fields"), "views": ("view ", "lgnprep render-views")}


def check_provenance(path, handle):
    """Raise :class:`ShardError` naming ``path`` if the shard is of another schema, of an unknown
    (newer or unreadable) lgnprep version, or if its attributes do not match their digest."""
    version = handle.attrs.get("schema_version")
    if version != SCHEMA_VERSION:
        kind, command = STAGE_COMMANDS.get(str(handle.attrs.get("stage", "")), ("", "its stage"))
        raise ShardError(f"{path}: {kind}shard of schema {version}, this lgnprep reads schema {SCHEMA_VERSION}: run "
                         f"{command} again into this folder (it rewrites the old shards)")
    written_by = handle.attrs.get("lgnprep_version")
    theirs, ours = _version_tuple(written_by), _version_tuple(__version__)
    if theirs is None or theirs > ours:
        raise ShardError(f"{path}: written by lgnprep {written_by!s:.40}, unknown to this lgnprep {__version__}: refused")
    stored = handle.attrs.get(DIGEST)
    if stored is None:
        raise ShardError(f"{path}: no attribute digest ({DIGEST}): written before lgnprep checked its metadata, or "
                         "not by lgnprep; run its stage again")
    if str(stored) != attributes_digest(handle):
        raise ShardError(f"{path}: attributes differ from their digest ({DIGEST}): the metadata was changed "
                         "(categories, covers, outfit.json); run its stage again")


def root_attributes(stage, config_hash, count, index, extra=None):
    attrs = {
        "schema_version": SCHEMA_VERSION,
        "lgnprep_version": __version__,
        "stage": stage,
        "config_hash": config_hash,
        "shard_index": index,
        "shard_count": count,
        **conventions.as_attributes(),
        "axes": "x left, y up, z front (the person faces +Z)",
        "checksums": "fletcher32 per chunk of every non-empty dataset",
    }
    attrs.update(extra or {})
    return attrs


def _datasets(handle):
    found = []
    handle.visititems(lambda name, item: found.append(name) if isinstance(item, h5py.Dataset) else None)
    return found


def _check_group(path, group, name):
    """Read every dataset under ``group`` (``name``: its path); raise naming the first damaged
    object. Broken metadata is named where it breaks (a group's links, a dataset's header)."""
    try:
        keys = list(group.keys())
    except READ_ERRORS as error:
        raise ShardError(f"{path}: group {name or '/'} is damaged ({error})")
    count = 0
    for key in keys:
        item_name = f"{name}/{key}"
        try:
            item = group[key]
            if isinstance(item, h5py.Dataset):
                item[()]
                count += 1
                continue
        except READ_ERRORS as error:
            raise ShardError(f"{path}: dataset {item_name} is damaged ({error})")
        count += _check_group(path, item, item_name)
    return count


def _open(path):
    """An open shard for reading; :class:`ShardError` naming the file if it cannot be opened."""
    try:
        return h5py.File(path, "r")
    except READ_ERRORS as error:
        raise ShardError(f"{path}: not a readable HDF5 shard ({error})")


def check_shard(path):
    """Read every dataset of a shard (verifying its checksums); raise :class:`ShardError`
    naming the file and the first damaged dataset. Returns the number of datasets."""
    path = Path(path)
    with _open(path) as handle:
        try:
            check_provenance(path, handle)
        except READ_ERRORS as error:
            raise ShardError(f"{path}: attributes are damaged ({error})")
        return _check_group(path, handle, "")


def shard_is_complete(path, expected_ids, config_hash, datasets, prefix=""):
    """True if ``path`` is marked complete, matches the config, holds exactly ``expected_ids``
    with every dataset, recorded no failure, and every checksum holds."""
    try:
        with h5py.File(path, "r") as handle:
            if not handle.attrs.get("complete", False) or handle.attrs.get("config_hash") != config_hash:
                return False
            if json.loads(handle.attrs.get("failed", "{}")):
                return False
            outfits = handle["outfits"]
            if sorted(outfits.keys()) != sorted(expected_ids):
                return False
            if any(prefix + name not in outfits[o] for o in expected_ids for name in datasets):
                return False
        check_shard(path)
        return True
    except (ShardError, *READ_ERRORS):
        return False


def read_outfit(path, outfit_id, datasets=None, prefix=""):
    """The datasets and attributes of one outfit of a shard, as a dict of numpy arrays.

    ``datasets``: names under ``/outfits/<id>/<prefix>``; by default every dataset there.
    A damaged dataset raises :class:`ShardError` naming it.
    """
    path = Path(path)
    with _open(path) as handle:
        try:
            group = handle["outfits"][outfit_id]
        except KeyError:
            raise LgnprepError(f"{path}: no outfit {outfit_id!r} (it holds {', '.join(handle['outfits'])})")
        if datasets is None:
            base = group[prefix.rstrip("/")] if prefix else group
            datasets = _datasets(base)
        data = {}
        for name in datasets:
            try:
                data[name] = group[prefix + name][()]
            except READ_ERRORS as error:
                raise ShardError(f"{path}: dataset /outfits/{outfit_id}/{prefix}{name} is damaged ({error})")
        for key in ("layer_names", "layer_categories", "covers"):
            data[key] = json.loads(group.attrs[key])
        data["pose"] = group.attrs["pose"]
        data["seed"] = int(group.attrs["seed"])
        data["outfit_json"] = json.loads(group.attrs["outfit_json"])
    return data


def outfit_ids(path):
    """Outfit ids of a shard, in the order written."""
    path = Path(path)
    with _open(path) as handle:
        try:
            return list(handle["outfits"].keys())
        except READ_ERRORS as error:
            raise ShardError(f"{path}: not a shard: no readable /outfits group ({error})")


def shard_stage(path):
    """``"fields"`` or ``"views"``: which stage wrote a shard."""
    with h5py.File(path, "r") as handle:
        stage = handle.attrs.get("stage")
        if stage is None:  # schema 1 had no stage attribute
            first = next(iter(handle["outfits"].values()), None)
            stage = "views" if first is not None and "views" in first else "fields"
    return str(stage)


def index_shards(folder):
    """``{outfit_id: (fields_path, views_path, n_views)}`` for outfits present in both kinds."""
    folder = Path(folder)
    fields, views = {}, {}
    for path in sorted(folder.glob("fields-*.h5")):
        with _open(path) as handle:
            check_provenance(path, handle)
        for outfit_id in outfit_ids(path):
            fields[outfit_id] = str(path)
    for path in sorted(folder.glob("views-*.h5")):
        with _open(path) as handle:
            check_provenance(path, handle)
            for outfit_id, group in handle["outfits"].items():
                views[outfit_id] = (str(path), group["views/rgb"].shape[0])
    common = sorted(set(fields) & set(views))
    if not common:
        raise LgnprepError(f"{folder}: no outfit has both a field shard (fields-*.h5) and a view shard "
                           "(views-*.h5): run lgnprep sample-fields and lgnprep render-views into it")
    return {o: (fields[o], views[o][0], views[o][1]) for o in common}
