"""HDF5 field shards: writing (atomically, one writer per file), checking, reading.

Schema: ``docs/shards.md``.
"""

import json
import os
from pathlib import Path

import h5py
import numpy as np

from lgnprep import __version__, conventions

SCHEMA_VERSION = 1
#: Compression of every sample dataset (measured in bench/sample_fields.py: see docs/shards.md).
COMPRESSION = "gzip"
COMPRESSION_OPTS = 4
DATASETS = ("sdf/points", "sdf/values", "sdf/gif", "sdf/source_layer", "surface/points", "surface/normals",
            "surface/layer", "gif/points", "gif/values", "gif/source_layer")


def shard_name(index, count, prefix="fields"):
    return f"{prefix}-{index:05d}-of-{count:05d}.h5"


def _chunks(data):
    if not len(data):
        return None
    if data.ndim >= 3:  # images: one view per chunk
        return (1,) + data.shape[1:]
    return (min(len(data), 16384),) + data.shape[1:]


def write_shard(path, results, root_attrs, compression=COMPRESSION, compression_opts=COMPRESSION_OPTS,
                datasets=DATASETS, prefix=""):
    """Write outfits' arrays to ``path`` via a temporary file renamed when complete.

    Each result holds ``meta`` (the outfit.json), ``seed``, ``layer_names``,
    ``layer_categories`` and one array per name in ``datasets``, stored under
    ``/outfits/<id>/<prefix><name>``.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with h5py.File(tmp, "w", track_order=True) as handle:
            for key, value in root_attrs.items():
                handle.attrs[key] = value
            group = handle.create_group("outfits")
            for result in results:
                meta = result["meta"]
                outfit = group.create_group(meta["id"])
                for name in datasets:
                    data = result[name]
                    outfit.create_dataset(prefix + name, data=data, chunks=_chunks(data),
                                          compression=compression if len(data) else None,
                                          compression_opts=compression_opts if compression == "gzip" and len(data) else None,
                                          shuffle=bool(len(data)))
                outfit.attrs["layer_names"] = json.dumps(result["layer_names"])
                outfit.attrs["layer_categories"] = json.dumps(result["layer_categories"])
                outfit.attrs["covers"] = json.dumps(meta["covers"])
                outfit.attrs["pose"] = meta["pose"]
                outfit.attrs["seed"] = int(result["seed"])
                outfit.attrs["outfit_json"] = json.dumps(meta)
            handle.attrs["outfit_count"] = len(results)
            handle.attrs["complete"] = True
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def shard_is_complete(path, expected_ids, config_hash, datasets=DATASETS, prefix=""):
    """True if ``path`` opens, is marked complete, matches the config and holds ``expected_ids``."""
    try:
        with h5py.File(path, "r") as handle:
            if not handle.attrs.get("complete", False) or handle.attrs.get("config_hash") != config_hash:
                return False
            if sorted(handle["outfits"].keys()) != sorted(expected_ids):
                return False
            for outfit in handle["outfits"].values():
                for name in datasets:
                    outfit[prefix + name].shape  # noqa: B018 - touching each dataset's header
            return True
    except (OSError, KeyError):
        return False


def root_attributes(config_hash, count, index, extra=None):
    attrs = {
        "schema_version": SCHEMA_VERSION,
        "lgnprep_version": __version__,
        "config_hash": config_hash,
        "shard_index": index,
        "shard_count": count,
        **{k: v for k, v in conventions.as_attributes().items()},
        "axes": "x left, y up, z front (the person faces +Z)",
    }
    attrs.update(extra or {})
    return attrs


def read_outfit(path, outfit_id, datasets=DATASETS, prefix=""):
    """Every dataset and attribute of one outfit group as a dict of numpy arrays."""
    with h5py.File(path, "r") as handle:
        group = handle["outfits"][outfit_id]
        data = {name: group[prefix + name][()] for name in datasets}
        for key in ("layer_names", "layer_categories", "covers"):
            data[key] = json.loads(group.attrs[key])
        data["pose"] = group.attrs["pose"]
        data["seed"] = int(group.attrs["seed"])
    return data


def outfit_ids(path):
    with h5py.File(path, "r") as handle:
        return list(handle["outfits"].keys())
