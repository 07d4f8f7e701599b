"""Seconds per outfit of ``sample-fields`` split by step (paper defaults), against the obvious
approach in the same run (trimesh distance + exact winding number for the sign, on a subset,
extrapolated); peak memory; gzip vs lzf for the shard.

    .venv/bin/python bench/sample_fields.py OUTFITS_FOLDER [--outfits 1]
"""

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np


def main():
    from lgnprep.config import SampleFieldsConfig
    from lgnprep.fields.sample import DATASETS, sample_outfit
    from lgnprep.io.shards import write_shard
    from lgnprep.outfits.folder import list_outfits

    parser = argparse.ArgumentParser()
    parser.add_argument("outfits", type=Path)
    parser.add_argument("--outfits", dest="count", type=int, default=1)
    parser.add_argument("--baseline-points", type=int, default=2000)
    args = parser.parse_args()
    folders = list_outfits(args.outfits)[: args.count]
    config = SampleFieldsConfig()
    for folder in folders:
        timings = {}
        start = time.perf_counter()
        result = sample_outfit(folder, config, seed=0, timings=timings)
        total = time.perf_counter() - start
        n_sdf = result["sdf/values"].size
        print(f"{folder.name}: {total:.1f} s for {len(result['sdf/points'])} SDF samples x "
              f"{result['sdf/values'].shape[1]} layers and {len(result['gif/points'])} GIF samples; "
              + ", ".join(f"{k} {v:.1f} s" for k, v in timings.items()))
        # baseline: trimesh closest point + exact winding number for the sign, on a subset
        import trimesh

        from lgnprep.outfits.folder import load_outfit
        from lgnprep.geometry.winding import winding_number

        _, layers = load_outfit(folder)
        subset = result["sdf/points"][: args.baseline_points].astype(np.float64)
        start = time.perf_counter()
        for layer in layers:
            mesh = trimesh.Trimesh(layer.vertices, layer.faces, process=False)
            _, distance, _ = trimesh.proximity.closest_point(mesh, subset)
            sign = np.where(winding_number(layer.vertices, layer.faces, subset, exact=True) > 0.5, -1, 1)
            _ = sign * distance
        per_value = (time.perf_counter() - start) / (len(subset) * len(layers))
        ours = timings["sdf"] / n_sdf
        print(f"  baseline SDF (trimesh + exact winding sign): {per_value * n_sdf:.0f} s extrapolated vs "
              f"ours {timings['sdf']:.1f} s: {per_value / ours:.0f}x")
        with tempfile.TemporaryDirectory() as tmp:
            result["seed"] = 0
            for compression in ("zstd", "gzip", "lzf"):
                path = Path(tmp) / f"{compression}.h5"
                start = time.perf_counter()
                write_shard(path, [result], {"config_hash": "bench"}, DATASETS, compression=compression)
                print(f"  {compression}: {path.stat().st_size / 1e6:.2f} MB, write {time.perf_counter() - start:.2f} s")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory {peak:.0f} MB")


if __name__ == "__main__":
    main()
