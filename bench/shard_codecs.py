"""Shard compression: bytes and read time per training item of every codec ``write_shard``
knows, on real field and view shards (the loader's reads: one view of every image dataset, a
window of 8,000/4,000/4,000 rows of the sample datasets), the chunk cache off as in the loader.

    .venv/bin/python bench/shard_codecs.py SHARDS

The shards are written again with each codec from the arrays of the first outfit of SHARDS.
"""

import argparse
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from lgnprep.io.shards import CODECS, _create
from lgnprep.net.data import FIELD_DATASETS, VIEW_DATASETS

WINDOWS = {"sdf": 8000, "gif": 4000, "surface": 4000}


def _arrays(shards):
    fields = sorted(Path(shards).glob("fields-*.h5"))[0]
    views = sorted(Path(shards).glob("views-*.h5"))[0]
    with h5py.File(fields) as f, h5py.File(views) as v:
        outfit = next(iter(v["outfits"]))
        return ({name: f["outfits"][outfit][name][()] for name in FIELD_DATASETS},
                {name: v["outfits"][outfit]["views"][name][()] for name in VIEW_DATASETS})


def compare(shards, repeats=3):
    """``[{codec, mb_fields, mb_views, write_s, read_ms}]``: per outfit, and per item read."""
    fields, views = _arrays(shards)
    n_views = len(views["rgb"])
    rng = np.random.default_rng(0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for codec in CODECS:
            sizes, start = {}, time.perf_counter()
            for kind, arrays in (("fields", fields), ("views", views)):
                path = Path(tmp) / f"{codec}-{kind}.h5"
                with h5py.File(path, "w") as handle:
                    for name, data in arrays.items():
                        _create(handle, name, data, codec)
                sizes[kind] = path.stat().st_size / 1e6
            write = time.perf_counter() - start
            with h5py.File(Path(tmp) / f"{codec}-fields.h5", rdcc_nbytes=0) as f, \
                    h5py.File(Path(tmp) / f"{codec}-views.h5", rdcc_nbytes=0) as v:
                handles = {**{n: f[n] for n in FIELD_DATASETS}, **{n: v[n] for n in VIEW_DATASETS}}
                start = time.perf_counter()
                for _ in range(repeats):
                    for view in range(n_views):
                        for name in VIEW_DATASETS:
                            handles[name][view]
                        for name in FIELD_DATASETS:
                            rows_n = len(fields[name])
                            n = min(WINDOWS[name.split("/")[0]], rows_n)
                            first = int(rng.integers(0, rows_n - n + 1))
                            handles[name][first:first + n]
                read = (time.perf_counter() - start) / (repeats * n_views)
            rows.append({"codec": codec, "mb_fields": sizes["fields"], "mb_views": sizes["views"], "write_s": write,
                         "read_ms": read * 1e3})
    return rows


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("shards", type=Path)
    args = parser.parse_args()
    rows = compare(args.shards)
    base = next(r for r in rows if r["codec"] == "gzip")
    for r in rows:
        print(f"{r['codec']:>5}: fields {r['mb_fields']:.2f} MB, views {r['mb_views']:.2f} MB per outfit, write "
              f"{r['write_s']:.2f} s, read {r['read_ms']:.1f} ms per item ({base['read_ms'] / r['read_ms']:.2f}x gzip)")


if __name__ == "__main__":
    main()
