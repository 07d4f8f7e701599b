"""Benchmark of the field core against the naive approach, in one run.

    .venv/bin/python bench/fields.py [--mesh PATH --units U] [--points 350000]

For one real garment (``../shared/realdata/da_tshirt.obj`` when present, else the built-in
T-shirt): winding numbers at the query points, the sparse watertight remesh at 256, and the
SDF; baselines: exact winding numbers, the dense 256^3 remesh, and trimesh's proximity-based
signed distance on a subset (extrapolated). Prints each time and the ratio.
"""

import argparse
import time
from pathlib import Path

import numpy as np
import trimesh

from lgnprep.geometry import signed_distance, watertight, winding_number
from lgnprep.geometry.shapes import demo_tshirt
from lgnprep.io import load_mesh

DEFAULT_MESH = Path(__file__).resolve().parents[2] / "shared" / "realdata" / "da_tshirt.obj"


def timed(function, *args, **kwargs):
    start = time.perf_counter()
    result = function(*args, **kwargs)
    return result, time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", type=Path, default=DEFAULT_MESH)
    parser.add_argument("--units", default="cm")
    parser.add_argument("--points", type=int, default=350_000)
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--baseline-subset", type=int, default=2_000)
    args = parser.parse_args()

    if args.mesh.exists():
        mesh = load_mesh(args.mesh, units=args.units)
        name, vertices, faces = args.mesh.name, mesh.vertices, mesh.faces
    else:
        name, (vertices, faces) = "builtin tshirt", demo_tshirt()
    rng = np.random.default_rng(0)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    surface, _ = trimesh.sample.sample_surface(trimesh.Trimesh(vertices, faces), args.points // 2, seed=0)
    points = np.concatenate([
        surface + rng.normal(scale=0.05, size=surface.shape),
        rng.uniform(lo - 0.1, hi + 0.1, size=(args.points - len(surface), 3)),
    ])
    print(f"{name}: {len(vertices)} vertices, {len(faces)} faces; {len(points):,} query points\n")

    rows = []
    _, t_fast = timed(winding_number, vertices, faces, points)
    subset = points[: args.points // 10]
    _, t_exact = timed(winding_number, vertices, faces, subset, exact=True)
    t_exact *= len(points) / len(subset)
    rows.append(("winding number (fast vs exact)", t_fast, t_exact))

    (closed_v, closed_f, info), t_sparse = timed(
        watertight, vertices, faces, resolution=args.resolution, return_info=True
    )
    _, t_dense = timed(watertight, vertices, faces, resolution=args.resolution, dense=True)
    rows.append((f"watertight {args.resolution} (sparse vs dense grid)", t_sparse, t_dense))

    _, t_sdf = timed(signed_distance, closed_v, closed_f, points)
    closed = trimesh.Trimesh(closed_v, closed_f, process=False)
    few = points[: args.baseline_subset]
    _, t_naive = timed(trimesh.proximity.signed_distance, closed, few)
    rows.append(("SDF (libigl vs trimesh.proximity, extrapolated)", t_sdf, t_naive * len(points) / len(few)))

    print(f"{'step':52s} {'lgnprep s':>10s} {'baseline s':>11s} {'ratio':>8s}")
    for step, ours, baseline in rows:
        print(f"{step:52s} {ours:10.3f} {baseline:11.3f} {baseline / ours:7.1f}x")
    print(
        f"\nremesh: grid {'x'.join(map(str, info.grid.shape))}, {info.evaluations:,} winding numbers "
        f"of {info.dense_evaluations:,} dense; {len(closed_f):,} faces"
    )
    print(f"winding numbers: {len(points) / t_fast:,.0f} points/s; SDF: {len(points) / t_sdf:,.0f} points/s")


if __name__ == "__main__":
    main()
