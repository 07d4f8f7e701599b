"""HDF5 shards: writing (atomically, one writer per file, a checksum on every dataset), checking
and reading. Field shards and view shards share this format; their datasets are declared by
their stages (:mod:`lgnprep.fields.stage`, :mod:`lgnprep.render.stage`), with dtypes and shapes
in :data:`SCHEMAS`. Schema: ``docs/shards.md``.

Every non-empty dataset is chunked and carries HDF5's Fletcher-32 checksum per chunk, so a
damaged byte is an error when it is read, never a silent wrong value: :func:`check_shard` reads
every dataset and names the first damaged one.

A shard from elsewhere is a stranger's file: every reader opens it through :func:`open_shard`,
which checks its layout against :data:`SCHEMAS` on the headers alone, before any data is read.
Only the datasets the schema lists may exist, with its dtypes, shapes (their sizes bounded by
:data:`MAX_SIZES`) and every chunk stored, in the file itself: an external or soft link, a
virtual dataset or external raw storage (data in another file, a device, a FIFO) is refused by
name. Values that must be finite are checked when read.
"""

import hashlib
import io
import json
import math
from pathlib import Path

import h5py
import hdf5plugin  # registers the Zstandard filter with HDF5 (readers need it too: docs/shards.md)
import numpy as np

from lgnprep import __version__, conventions
from lgnprep.categories import NET_SLOTS as SLOTS
from lgnprep.errors import LgnprepError, ShardError
from lgnprep.io.atomic import atomic_path
from lgnprep.io.safety import is_regular_file, quote, safe_component

#: 4: ``sdf/beside`` (samples beside a garment, not under it: the covering check leaves them
#: out); 3: indicator masks sampled along the ray, without specks (2: at the midpoint of the layer's
#: front and back); 2: rows of the sample groups in a seeded shuffled order, Zstandard
#: compression (1: rows in sampling order, gzip). A shard of another version is not complete
#: (it is written again).
SCHEMA_VERSION = 4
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
    (newer or unreadable) lgnprep version, if its layout is not the schema's
    (:func:`check_layout`, on the headers, before any data is read), or if its attributes do not
    match their digest."""
    version = handle.attrs.get("schema_version")
    if version != SCHEMA_VERSION:
        kind, command = STAGE_COMMANDS.get(str(handle.attrs.get("stage", "")), ("", "its stage"))
        raise ShardError(f"{path}: {kind}shard of schema {str(version)[:40]}, this lgnprep reads schema "
                         f"{SCHEMA_VERSION}: run {command} again into this folder (it rewrites the old shards)")
    written_by = handle.attrs.get("lgnprep_version")
    theirs, ours = _version_tuple(written_by), _version_tuple(__version__)
    if theirs is None or theirs > ours:
        raise ShardError(f"{path}: written by lgnprep {written_by!s:.40}, unknown to this lgnprep {__version__}: refused")
    # the layout first: the digest walks every object, and only in-file ones may be walked
    check_layout(path, handle)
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


#: What a shard of each stage holds per outfit, under ``/outfits/<id>/``: dataset -> (dtype,
#: shape). A number is a fixed size; a letter is a size all datasets of the outfit that name it
#: share (``L``: its layers, body included, as many as its ``layer_names``; ``P``, ``S``, ``G``:
#: the rows of the ``sdf/``, ``surface/``, ``gif/`` samples; ``V`` views of ``H x W`` pixels).
#: Nothing else may exist in a shard (docs/shards.md); the stages' own lists of datasets
#: (:mod:`lgnprep.fields.sample`, :mod:`lgnprep.render.views`) are these names.
SCHEMAS = {
    "fields": {
        "sdf/points": ("float32", ("P", 3)), "sdf/values": ("float32", ("P", "L")),
        "sdf/gif": ("uint8", ("P", "L")), "sdf/source_layer": ("int8", ("P",)),
        "sdf/beside": ("uint8", ("P", "L")),
        "surface/points": ("float32", ("S", 3)), "surface/normals": ("float32", ("S", 3)),
        "surface/layer": ("int8", ("S",)),
        "gif/points": ("float32", ("G", 3)), "gif/values": ("uint8", ("G", "L")),
        "gif/source_layer": ("int8", ("G",)),
    },
    "views": {
        "views/rgb": ("uint8", ("V", "H", "W", 3)), "views/normal_front": ("uint8", ("V", "H", "W", 3)),
        "views/normal_back": ("uint8", ("V", "H", "W", 3)), "views/segmentation": ("uint8", ("V", "H", "W")),
        "views/mask_complete": ("bool", ("V", "L", "H", "W")), "views/mask_visible": ("bool", ("V", "L", "H", "W")),
        "views/mask_indicator": ("bool", ("V", "L", "H", "W")), "views/depth": ("float32", ("V", "H", "W")),
        "views/calib": ("float32", ("V", 4, 4)), "views/azimuth_deg": ("float32", ("V",)),
    },
}
#: The largest size of each letter a shard may declare, checked on the headers before anything
#: is read (a header can declare 10^11 rows that no file stores): as far as the config's own
#: ceilings reach (lgnprep/config.py: 5,000,000 samples per layer and kind, 360 views of at most
#: 4096 px), with 16 layers.
MAX_LAYERS = 16
MAX_SIZES = {"L": MAX_LAYERS, "P": 2 * 5_000_000 * MAX_LAYERS, "S": 5_000_000 * MAX_LAYERS,
             "G": 3 * 5_000_000 * MAX_LAYERS, "V": 360, "H": 4096, "W": 4096}
#: Datasets whose values must be finite (``views/depth`` is ``inf`` on the background, never NaN).
FINITE = ("sdf/points", "sdf/values", "surface/points", "surface/normals", "gif/points", "views/calib",
          "views/azimuth_deg")
NOT_NAN = ("views/depth",)


def _tree(schema):
    """``{"sdf/points": spec}`` -> ``{"sdf": {"points": spec}}``."""
    tree = {}
    for name, spec in schema.items():
        *groups, leaf = name.split("/")
        node = tree
        for group in groups:
            node = node.setdefault(group, {})
        node[leaf] = spec
    return tree


def _short(error):
    """The first line of an h5py error, at most 160 characters (some hold a whole path chain)."""
    return (str(error).strip().splitlines() or [type(error).__name__])[0][:160]


def _member(path, group, where, key):
    """``group[key]`` when it is a hard link (an object of this file); a :class:`ShardError`
    naming the link otherwise. Soft and external links are never followed."""
    name = f"{where}/{key}"
    try:
        link = group.get(key, getlink=True)
    except READ_ERRORS + (TypeError,) as error:
        raise ShardError(f"{path}: link {quote(name)} is damaged or of an unknown class ({_short(error)})")
    if isinstance(link, h5py.ExternalLink):
        raise ShardError(f"{path}: {quote(name)} is an external link (to {quote(link.filename, 60)}:"
                         f"{quote(link.path, 40)}): a shard holds its data itself; refused, not followed")
    if isinstance(link, h5py.SoftLink):
        raise ShardError(f"{path}: {quote(name)} is a soft link (to {quote(link.path, 60)}): a shard holds "
                         "its datasets themselves; refused, not followed")
    try:
        return group[key]
    except READ_ERRORS as error:
        raise ShardError(f"{path}: {quote(name)} is damaged ({_short(error)})")


def _check_dataset(path, name, dataset, spec, sizes):
    """One dataset's storage (in this file, every chunk stored), dtype and shape against ``spec``;
    ``sizes``: the letters' sizes the outfit's datasets declared so far (updated)."""
    try:
        plist = dataset.id.get_create_plist()
        layout, external = plist.get_layout(), plist.get_external_count()
        where = plist.get_external(0)[0] if external else b""
        dtype, shape, chunks = dataset.dtype, dataset.shape, dataset.chunks
    except READ_ERRORS as error:
        raise ShardError(f"{path}: dataset {name} is damaged ({_short(error)})")
    if layout == h5py.h5d.VIRTUAL:
        raise ShardError(f"{path}: dataset {name} is a virtual dataset (its data lies in other files): a shard "
                         "holds its data itself; refused, not read")
    if external:
        raise ShardError(f"{path}: dataset {name} keeps its data outside the shard (external storage in "
                         f"{quote(where.decode(errors='replace'), 60)}): refused, not read")
    if layout not in (h5py.h5d.CHUNKED, h5py.h5d.CONTIGUOUS):
        raise ShardError(f"{path}: dataset {name} has storage layout {layout}, expected chunked or contiguous: refused")
    kind, dims = spec
    expected = "(" + ", ".join(map(str, dims)) + ")"
    if dtype != np.dtype(kind):
        raise ShardError(f"{path}: dataset {name} is {dtype}, the schema's is {kind}: refused")
    if len(shape) != len(dims):
        raise ShardError(f"{path}: dataset {name} has shape {shape}, the schema's is {expected}: refused")
    for size, dim in zip(shape, dims):
        if isinstance(dim, int):
            if size != dim:
                raise ShardError(f"{path}: dataset {name} has shape {shape}, the schema's is {expected}: refused")
            continue
        if size > MAX_SIZES[dim]:
            raise ShardError(f"{path}: dataset {name} declares {dim} = {size:,} (shape {shape}), more than a shard "
                             f"may hold ({MAX_SIZES[dim]:,}): refused before reading")
        if sizes.setdefault(dim, size) != size:
            raise ShardError(f"{path}: dataset {name} has {dim} = {size:,}, the outfit's other datasets "
                             f"{sizes[dim]:,}: refused")
    if dataset.size == 0:
        return
    if layout == h5py.h5d.CHUNKED:
        wanted = math.prod(math.ceil(s / c) for s, c in zip(shape, chunks))
        stored = dataset.id.get_num_chunks()
        if stored != wanted:
            raise ShardError(f"{path}: dataset {name} declares shape {shape} but stores {stored:,} of its {wanted:,} "
                             "chunks (the rest would read as zeros): refused")
    elif dataset.id.get_storage_size() != dataset.size * dtype.itemsize:
        raise ShardError(f"{path}: dataset {name} declares shape {shape} ({dataset.size * dtype.itemsize:,} bytes) "
                         f"but stores {dataset.id.get_storage_size():,} bytes: refused")


def _walk(path, group, where, tree, sizes):
    """Check the members of ``group`` (``where``: its name) against ``tree`` (name -> subtree, or
    a dataset's spec) on the headers alone; returns the number of datasets."""
    try:
        names = list(group.keys())
    except READ_ERRORS as error:
        raise ShardError(f"{path}: group {where or '/'} is damaged ({_short(error)})")
    unknown = [key for key in names if key not in tree]
    if unknown:
        raise ShardError(f"{path}: {quote(f'{where}/{unknown[0]}')} is not in the shard schema (a {where or '/'} "
                         f"holds {', '.join(tree)}): refused")
    missing = [key for key in tree if key not in names]
    if missing:
        raise ShardError(f"{path}: {where}/{missing[0]} is missing (the schema's {where or '/'} holds "
                         f"{', '.join(tree)}): refused")
    count = 0
    for key in names:
        item, spec = _member(path, group, where, key), tree[key]
        if isinstance(spec, dict):
            if not isinstance(item, h5py.Group):
                raise ShardError(f"{path}: {where}/{key} is not a group, the schema's is: refused")
            count += _walk(path, item, f"{where}/{key}", spec, sizes)
        else:
            if not isinstance(item, h5py.Dataset):
                raise ShardError(f"{path}: {where}/{key} is not a dataset, the schema's is: refused")
            _check_dataset(path, f"{where}/{key}", item, spec, sizes)
            count += 1
    return count


def _check_layers(path, where, group, layers):
    """The outfit's ``layer_names``, ``layer_categories`` and ``covers`` attributes: JSON lists
    of ``layers`` names, of known categories, and of ``[outer, inner]`` layer indices."""
    try:
        names, categories, covers = (json.loads(group.attrs[key]) for key in ("layer_names", "layer_categories",
                                                                                "covers"))
    except (*READ_ERRORS, TypeError) as error:
        raise ShardError(f"{path}: {where}: attributes layer_names, layer_categories, covers missing or not "
                         f"JSON ({_short(error)}): refused")
    if not (isinstance(names, list) and isinstance(categories, list) and len(names) == len(categories) == layers
            and all(isinstance(c, str) and c in SLOTS for c in categories)):
        raise ShardError(f"{path}: {where}: layer_names {quote(names, 60)} and layer_categories "
                         f"{quote(categories, 60)} are not {layers} layers of known categories ({', '.join(SLOTS)}): "
                         "refused")
    if not (isinstance(covers, list) and all(
            isinstance(pair, list) and len(pair) == 2 and all(type(k) is int and 0 <= k < layers for k in pair)
            for pair in covers)):
        raise ShardError(f"{path}: {where}: covers {quote(covers, 60)} is not a list of [outer, inner] layer "
                         f"indices below {layers}: refused")


def check_layout(path, handle):
    """Raise :class:`ShardError` naming ``path`` and the object unless the shard's layout is its
    stage's schema (:data:`SCHEMAS`): exactly its groups and datasets, hard links only, datasets
    stored in this file (chunked or contiguous, every chunk stored; no virtual dataset, no
    external storage) with the schema's dtypes and shapes, sizes within :data:`MAX_SIZES`, and
    each outfit's layer attributes as wide as its datasets. Reads headers only, never data.
    Returns the number of datasets."""
    stage = handle.attrs.get("stage")
    if str(stage) not in SCHEMAS:
        raise ShardError(f"{path}: stage {quote(stage, 40)} is unknown (expected {' or '.join(SCHEMAS)}): refused")
    tree = _tree(SCHEMAS[str(stage)])
    try:
        names = list(handle.keys())
    except READ_ERRORS as error:
        raise ShardError(f"{path}: group / is damaged ({_short(error)})")
    if names != ["outfits"]:
        raise ShardError(f"{path}: the root holds {quote(names, 80)}, the schema's only 'outfits': refused")
    outfits = _member(path, handle, "", "outfits")
    if not isinstance(outfits, h5py.Group):
        raise ShardError(f"{path}: /outfits is not a group: refused")
    try:
        ids = list(outfits.keys())
    except READ_ERRORS as error:
        raise ShardError(f"{path}: group /outfits is damaged ({_short(error)})")
    count = 0
    for outfit_id in ids:
        try:
            safe_component(outfit_id, path, "outfit id")
        except LgnprepError as error:
            raise ShardError(str(error)) from None
        where = f"/outfits/{outfit_id}"
        group = _member(path, outfits, "/outfits", outfit_id)
        if not isinstance(group, h5py.Group):
            raise ShardError(f"{path}: {where} is not a group: refused")
        sizes = {}
        count += _walk(path, group, where, tree, sizes)
        _check_layers(path, where, group, sizes["L"])
    return count


def open_shard(path):
    """An open shard for reading, its provenance and layout checked (:func:`check_provenance`):
    :class:`ShardError` naming the file if it cannot be opened or is refused."""
    if not is_regular_file(path):  # a FIFO would block the open, a device be read
        raise ShardError(f"{path}: not a regular file (a shard must be one): refused")
    try:
        handle = h5py.File(path, "r")
    except READ_ERRORS as error:
        raise ShardError(f"{path}: not a readable HDF5 shard ({_short(error)})")
    try:
        check_provenance(path, handle)
    except READ_ERRORS as error:
        handle.close()
        raise ShardError(f"{path}: attributes are damaged ({_short(error)})") from None
    except BaseException:
        handle.close()
        raise
    return handle


def _finite(path, name, values):
    """Raise :class:`ShardError` if the dataset ``name`` that must be finite holds NaN or inf."""
    relative = name.split("/", 3)[-1]  # /outfits/<id>/<name in the schema>
    if relative in FINITE:
        bad = ~np.isfinite(values)
    elif relative in NOT_NAN:
        bad = np.isnan(values)
    else:
        return
    if bad.any():
        raise ShardError(f"{path}: dataset {name} holds {int(bad.sum()):,} non-finite values (NaN or inf), "
                         "refused")


def check_values(outfit_id, result, datasets, prefix=""):
    """Before an outfit is written: raise :class:`ShardError` naming the outfit and the dataset
    if one of ``result``'s arrays that must be finite (:data:`FINITE`) holds NaN or inf."""
    for name in datasets:
        _finite(f"outfit {outfit_id}", f"/outfits/{outfit_id}/{prefix}{name}", np.asarray(result[name]))


def _read(path, dataset, name):
    """A dataset's values, its checksums verified and, where the schema asks, finite."""
    try:
        values = dataset[()]
    except READ_ERRORS as error:
        raise ShardError(f"{path}: dataset {name} is damaged ({_short(error)})")
    _finite(path, name, values)
    return values


def check_shard(path):
    """Check a shard's provenance and layout, then read every dataset (verifying its checksums
    and that the values that must be finite are); raise :class:`ShardError` naming the file and
    the first damaged dataset. Returns the number of datasets."""
    path = Path(path)
    with open_shard(path) as handle:
        schema = SCHEMAS[str(handle.attrs["stage"])]
        for outfit_id, group in handle["outfits"].items():
            for name in schema:
                _read(path, group[name], f"/outfits/{outfit_id}/{name}")
        return len(handle["outfits"]) * len(schema)


def shard_is_complete(path, expected_ids, config_hash, datasets, prefix=""):
    """True if ``path`` is marked complete, matches the config, holds exactly ``expected_ids``
    with every dataset, recorded no failure, and every checksum holds."""
    try:
        with open_shard(path) as handle:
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
    A damaged dataset, or non-finite values where the schema wants finite ones, raise
    :class:`ShardError` naming it.
    """
    path = Path(path)
    with open_shard(path) as handle:
        outfits = handle["outfits"]
        if outfit_id not in outfits:
            raise LgnprepError(f"{path}: no outfit {quote(outfit_id)} (it holds {', '.join(list(outfits)[:20])})")
        group = outfits[outfit_id]
        if datasets is None:
            schema = SCHEMAS[str(handle.attrs["stage"])]
            datasets = [name[len(prefix):] for name in schema if name.startswith(prefix)]
        data = {}
        for name in datasets:
            data[name] = _read(path, group[prefix + name], f"/outfits/{outfit_id}/{prefix}{name}")
        for key in ("layer_names", "layer_categories", "covers"):
            data[key] = json.loads(group.attrs[key])
        data["pose"] = group.attrs["pose"]
        data["seed"] = int(group.attrs["seed"])
        data["outfit_json"] = json.loads(group.attrs["outfit_json"])
    return data


def outfit_ids(path):
    """Outfit ids of a shard, in the order written."""
    with open_shard(Path(path)) as handle:
        return list(handle["outfits"].keys())


def shard_stage(path):
    """``"fields"`` or ``"views"``: which stage wrote a shard."""
    with open_shard(Path(path)) as handle:
        return str(handle.attrs["stage"])


#: Field datasets that :func:`index_shards` reads whole, to refuse non-finite training samples
#: before training starts (a NaN would turn every loss into NaN).
INDEX_FINITE = ("sdf/points", "sdf/values", "surface/points", "surface/normals", "gif/points")


def index_shards(folder):
    """``{outfit_id: (fields_path, views_path, n_views)}`` for outfits present in both kinds.

    Every shard's provenance and layout are checked, and every outfit's field samples and view
    cameras must be finite: a shard that fails is refused by name."""
    folder = Path(folder)
    fields, views = {}, {}
    for path in sorted(folder.glob("fields-*.h5")):
        with open_shard(path) as handle:
            for outfit_id, group in handle["outfits"].items():
                for name in INDEX_FINITE:
                    _read(path, group[name], f"/outfits/{outfit_id}/{name}")
                fields[outfit_id] = str(path)
    for path in sorted(folder.glob("views-*.h5")):
        with open_shard(path) as handle:
            for outfit_id, group in handle["outfits"].items():
                _read(path, group["views/calib"], f"/outfits/{outfit_id}/views/calib")
                views[outfit_id] = (str(path), group["views/rgb"].shape[0])
    common = sorted(set(fields) & set(views))
    if not common:
        raise LgnprepError(f"{folder}: no outfit has both a field shard (fields-*.h5) and a view shard "
                           "(views-*.h5): run lgnprep sample-fields and lgnprep render-views into it")
    return {o: (fields[o], views[o][0], views[o][1]) for o in common}
