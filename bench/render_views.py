"""Seconds per outfit for ``render-views`` (all views, all passes: the geometric ones rasterised
on the CPU, the RGB image by pyrender headless) split by pass, against ray casting with embree
(trimesh) for the complete masks and the front/back normal maps, measured in the same run.

    .venv/bin/python bench/render_views.py OUTFIT_FOLDER [--views 8] [--size 512]
"""

import argparse
import time
from pathlib import Path

import numpy as np


def raycast_masks_and_normals(layers, calib, size):
    """Per layer, complete mask by embree rays; front/back normals of the whole outfit."""
    import trimesh

    inverse = np.linalg.inv(calib.astype(np.float64))
    grid = (np.arange(size) + 0.5) / size * 2 - 1
    x, y = np.meshgrid(grid, grid)
    start = np.stack([x, y, np.full_like(x, -10.0), np.ones_like(x)], axis=-1).reshape(-1, 4) @ inverse.T
    end = np.stack([x, y, np.full_like(x, 10.0), np.ones_like(x)], axis=-1).reshape(-1, 4) @ inverse.T
    direction = end[:, :3] - start[:, :3]
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    timings = {"masks": 0.0, "normals": 0.0}
    t = time.perf_counter()
    masks = []
    for layer in layers:
        engine = trimesh.Trimesh(layer.vertices, layer.faces, process=False).ray
        masks.append(engine.intersects_any(start[:, :3], direction).reshape(size, size))
    timings["masks"] = time.perf_counter() - t
    t = time.perf_counter()
    merged = trimesh.util.concatenate([trimesh.Trimesh(l.vertices, l.faces, process=False) for l in layers])
    engine = merged.ray
    face, ray, location = engine.intersects_id(start[:, :3], direction, multiple_hits=True, return_locations=True)
    distance = np.einsum("ij,ij->i", location - start[ray, :3], direction[ray])
    order = np.lexsort((distance, ray))
    ray, face = ray[order], face[order]
    first = np.r_[True, ray[1:] != ray[:-1]]
    last = np.r_[ray[1:] != ray[:-1], True]
    front = np.zeros((size * size, 3))
    back = np.zeros((size * size, 3))
    front[ray[first]] = merged.face_normals[face[first]]
    back[ray[last]] = merged.face_normals[face[last]]
    timings["normals"] = time.perf_counter() - t
    return masks, front.reshape(size, size, 3), back.reshape(size, size, 3), timings


def main():
    from lgnprep.outfits.folder import load_outfit
    from lgnprep.config import RenderViewsConfig
    from lgnprep.render.views import render_outfit

    parser = argparse.ArgumentParser()
    parser.add_argument("outfit", type=Path)
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--size", type=int, default=512)
    args = parser.parse_args()
    timings = {}
    start = time.perf_counter()
    views = render_outfit(args.outfit, RenderViewsConfig(views=args.views, size=args.size), seed=0, timings=timings)
    total = time.perf_counter() - start
    print(f"render-views: {total:.1f} s for {args.views} views at {args.size} px, all passes: "
          + ", ".join(f"{k} {v:.1f} s" for k, v in timings.items()))
    _, layers = load_outfit(args.outfit)
    ray_t = {"masks": 0.0, "normals": 0.0}
    agree = []
    for v in range(args.views):
        masks, _, _, t = raycast_masks_and_normals(layers, views["calib"][v], args.size)
        for key in ray_t:
            ray_t[key] += t[key]
        agree += [(m == views["mask_complete"][v, k]).mean() for k, m in enumerate(masks)]
    print(f"embree ray casting: complete masks {ray_t['masks']:.1f} s vs the rasterised depth passes "
          f"{timings['depth']:.1f} s ({ray_t['masks'] / timings['depth']:.1f}x); front+back normals "
          f"{ray_t['normals']:.1f} s vs the rasterised normals {timings['normals']:.1f} s "
          f"({ray_t['normals'] / timings['normals']:.1f}x); masks agree on {np.mean(agree) * 100:.2f}% of pixels")


if __name__ == "__main__":
    main()
