"""Fabric detail in the training views (issue 40's measure): every outfit of a folder rendered in
2 views (front and back) at 256 px; for each garment layer, the standard deviation of the grey
image's Laplacian (scipy's 5-point stencil, grey levels 0-255) over the pixels where that layer is
the visible one, eroded by 2 pixels so that silhouettes and the borders between layers do not
count, both views pooled. A layer "shows fabric detail" at 10 or more. Prints each layer (its
fabric's kind), then the share that shows detail and the median; ``--json`` writes the rows.

    .venv/bin/python bench/fabric_detail.py OUTFITS [--size 256] [--json rows.json]
"""

import argparse
import json
from pathlib import Path

import numpy as np
import scipy.ndimage as ndi

DETAIL = 10.0


def layer_detail(out, layer):
    """The Laplacian's std over ``layer``'s visible pixels in every view of ``out`` (0 when fewer
    than 50 pixels are left)."""
    values = []
    for view in range(len(out["rgb"])):
        region = ndi.binary_erosion(out["mask_visible"][view, layer], iterations=2)
        grey = out["rgb"][view].astype(np.float64).mean(axis=2)
        values.append(ndi.laplace(grey)[region])
    values = np.concatenate(values)
    return (float(values.std()) if len(values) >= 50 else 0.0), int(len(values))


def main():
    from lgnprep.config import RenderViewsConfig
    from lgnprep.outfits.folder import load_outfit
    from lgnprep.render.views import render_outfit

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("outfits", type=Path)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    rows = []
    for folder in sorted(p for p in args.outfits.iterdir() if (p / "outfit.json").is_file()):
        out = render_outfit(folder, RenderViewsConfig(views=2, size=args.size), seed=0)
        meta, _ = load_outfit(folder)
        for layer in range(1, len(out["layer_names"])):
            detail, pixels = layer_detail(out, layer)
            kind = (meta["layers"][layer].get("fabric") or {}).get("kind")
            rows.append({"outfit": folder.name, "layer": layer, "category": out["layer_categories"][layer],
                         "kind": kind, "pixels": pixels, "laplacian_std": detail})
            print(f"{folder.name} layer {layer} {out['layer_categories'][layer]:6s} {str(kind):8s} "
                  f"{pixels:6d} px  {detail:5.1f}", flush=True)
    stds = np.array([row["laplacian_std"] for row in rows])
    print(f"{len(rows)} garment layers at {args.size} px: {np.mean(stds >= DETAIL) * 100:.0f}% show fabric "
          f"detail (Laplacian std >= {DETAIL:g}), median {np.median(stds):.1f}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
