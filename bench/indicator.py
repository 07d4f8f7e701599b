"""Noise of the indicator masks: connected components of each garment's indicator mask and of
its complement (within the layer's complete mask), the components under 4 pixels, and the share
of the complete mask's pixels that flip when the camera moves by half a pixel (up), beside the
share of the complete mask's own pixels that flip (its outline moving: the yardstick).

    .venv/bin/python bench/indicator.py OUTFIT_FOLDER [...] [--size 512] [--views 8]

"Under 4 px" counts the components under 4 pixels away from the layer's outline (within 2
pixels of it the layer itself is as thin). The numbers of docs/shards.md ("Indicator masks") came from the README demo's outfits.
"""

import argparse

import numpy as np
import scipy.ndimage


def components(mask, layer=None):
    """``(count, count under 4 pixels)`` of the 8-connected components of ``mask``; with the
    layer's complete mask ``layer``, the small ones count only where the layer is thicker than
    4 pixels (a component reaching within 2 pixels of the layer's outline is left out: the
    layer itself is thinner there)."""
    labels, count = scipy.ndimage.label(mask, structure=np.ones((3, 3)))
    sizes = np.bincount(labels.ravel())
    small = np.flatnonzero(sizes < 4)
    small = small[small > 0]  # label 0: the background
    if layer is not None and len(small):
        core = scipy.ndimage.binary_erosion(layer, structure=np.ones((3, 3)), iterations=2)
        near_outline = np.unique(labels[(labels > 0) & ~core])
        small = np.setdiff1d(small, near_outline)
    return int(count), int(len(small))


def measure(folder, size, views):
    from lgnprep.outfits.folder import load_outfit
    from lgnprep.render.views import RenderViewsConfig, fit_frame, render_outfit

    config = RenderViewsConfig(views=views, size=size)
    _, layers = load_outfit(folder)
    center, half = fit_frame(layers, config.margin)
    a = render_outfit(folder, config, seed=0, frame=(center, half))
    shifted = render_outfit(folder, config, seed=0, frame=(center + [0.0, half / size, 0.0], half))
    rows = []
    for layer in range(1, len(layers)):
        for view in range(views):
            indicator, complete = a["mask_indicator"][view, layer], a["mask_complete"][view, layer]
            if not complete.any():
                continue
            flips = indicator ^ shifted["mask_indicator"][view, layer]
            union = complete | shifted["mask_complete"][view, layer]
            outline = complete ^ shifted["mask_complete"][view, layer]  # the yardstick: the layer's own
            rows.append((a["layer_names"][layer], view, *components(indicator, complete),
                         *components(complete & ~indicator, complete),
                         float(flips.sum() / union.sum()), float(outline.sum() / union.sum())))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+")
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--views", type=int, default=8)
    args = parser.parse_args()
    print("| outfit | layer | view | components | under 4 px inside | complement components | under 4 px inside "
          "| flip share | complete mask's |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = []
    for folder in args.folders:
        outfit = folder.rstrip("/").split("/")[-1]
        for name, view, n, small, m, small_c, flip, outline in measure(folder, args.size, args.views):
            print(f"| {outfit} | {name} | {view} | {n} | {small} | {m} | {small_c} | {flip:.4f} | {outline:.4f} |")
            rows.append((n, small, m, small_c, flip, outline))
    rows = np.asarray(rows)
    print(f"{len(rows)} masks: {int(rows[:, 0].sum())} components ({int(rows[:, 1].sum())} under 4 px), complement "
          f"{int(rows[:, 2].sum())} ({int(rows[:, 3].sum())} under 4 px); flip share mean {rows[:, 4].mean():.4f}, "
          f"max {rows[:, 4].max():.4f} (the complete masks themselves: mean {rows[:, 5].mean():.4f})")

if __name__ == "__main__":
    main()
