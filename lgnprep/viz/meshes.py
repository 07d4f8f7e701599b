"""Orthographic previews of meshes: flat-shaded triangles, z-buffered, laid out with matplotlib.

Good enough to look at garments, bodies and outfits without an OpenGL stack.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lgnprep.io.atomic import atomic_path  # noqa: E402
from lgnprep.viz.raster import rasterize  # noqa: E402

#: View name -> (horizontal axis, sign), (vertical axis, sign), (depth axis towards viewer, sign)
VIEWS = {
    "front": ((0, 1.0), (1, 1.0), (2, 1.0)),
    "side": ((2, 1.0), (1, 1.0), (0, -1.0)),  # seen from the person's right (-X)
    "back": ((0, -1.0), (1, 1.0), (2, -1.0)),
}
LIGHT = np.array([0.3, 0.5, 1.0]) / np.linalg.norm([0.3, 0.5, 1.0])


def draw_meshes(ax, meshes, view="front", pixels=480):
    """Draw ``[(vertices (V, 3), faces (F, 3), rgb), ...]`` on ``ax`` from a named view; ``rgb``
    is one colour ``(3,)`` or one per face ``(F, 3)``. Flat-shaded (two-sided: open garments),
    rasterised with a z-buffer (:mod:`lgnprep.viz.raster`) at ``pixels`` along the longer side."""

    (h, hs), (v, vs), (d, ds) = VIEWS[view]
    corners, depths, colours = [], [], []
    for vertices, faces, rgb in meshes:
        tri = np.asarray(vertices, dtype=float)[faces]  # (F, 3, 3)
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-20)
        view_normal = np.stack([normal[:, h] * hs, normal[:, v] * vs, normal[:, d] * ds], axis=1)
        shade = 0.25 + 0.75 * np.abs(view_normal @ LIGHT)
        corners.append(np.stack([tri[..., h] * hs, tri[..., v] * vs], axis=-1))
        base = np.asarray(rgb, dtype=float)
        colours.append(shade[:, None] * (base if base.ndim == 2 else base[None]))
        depths.append(tri[..., d] * ds)
    corners, depths, colours = (np.concatenate(x) for x in (corners, depths, colours))
    flat = corners.reshape(-1, 2)
    low, high = flat.min(axis=0), flat.max(axis=0)
    pad = 0.03 * (high - low).max()
    low, high = low - pad, high + pad
    scale = pixels / (high - low).max()
    width, height = (np.ceil((high - low) * scale).astype(int) + 1).tolist()
    xy = np.stack([(corners[..., 0] - low[0]) * scale, (high[1] - corners[..., 1]) * scale], axis=-1)
    image, _ = rasterize(xy, depths, np.clip(colours, 0, 1), width, height)
    ax.imshow(image, extent=(low[0], low[0] + width / scale, high[1] - height / scale, high[1]),
              interpolation="antialiased")
    ax.set_aspect("equal")
    ax.set_axis_off()


def contact_sheet(path, items, views=("front", "side"), panel=2.4, columns=None):
    """Write a PNG grid: one column per item, one row per view.

    ``items`` is ``[(title, [(vertices, faces, rgb), ...]), ...]``; an item's meshes may also be
    ``{view: [(vertices, faces, rgb), ...]}``, one list per view (flat sewing panels face the
    viewer in each).
    """
    columns = columns or len(items)
    rows = int(np.ceil(len(items) / columns)) * len(views)
    fig, axes = plt.subplots(rows, columns, figsize=(panel * columns, panel * 1.6 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.set_axis_off()
    for index, (title, meshes) in enumerate(items):
        block, column = divmod(index, columns)
        for k, view in enumerate(views):
            ax = axes[block * len(views) + k, column]
            draw_meshes(ax, meshes[view] if isinstance(meshes, dict) else meshes, view)
            ax.set_title(f"{title} ({view})", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    plt.close(fig)
