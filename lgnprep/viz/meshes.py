"""Orthographic previews of meshes: flat-shaded triangles drawn back to front (matplotlib).

Good enough to look at garments, bodies and outfits without an OpenGL stack.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from lgnprep.io.atomic import atomic_path  # noqa: E402

#: View name -> (horizontal axis, sign), (vertical axis, sign), (depth axis towards viewer, sign)
VIEWS = {
    "front": ((0, 1.0), (1, 1.0), (2, 1.0)),
    "side": ((2, 1.0), (1, 1.0), (0, -1.0)),  # seen from the person's right (-X)
    "back": ((0, -1.0), (1, 1.0), (2, -1.0)),
}
LIGHT = np.array([0.3, 0.5, 1.0]) / np.linalg.norm([0.3, 0.5, 1.0])


def draw_meshes(ax, meshes, view="front"):
    """Draw ``[(vertices (V, 3), faces (F, 3), rgb), ...]`` on ``ax`` from a named view; ``rgb``
    is one colour ``(3,)`` or one per face ``(F, 3)``."""
    (h, hs), (v, vs), (d, ds) = VIEWS[view]
    polygons, colours, depths = [], [], []
    for vertices, faces, rgb in meshes:
        tri = vertices[faces]  # (F, 3, 3)
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-20)
        view_normal = np.stack([normal[:, h] * hs, normal[:, v] * vs, normal[:, d] * ds], axis=1)
        shade = 0.25 + 0.75 * np.abs(view_normal @ LIGHT)  # two-sided: open garments
        polygons.append(np.stack([tri[..., h] * hs, tri[..., v] * vs], axis=-1))
        base = np.asarray(rgb, dtype=float)
        colours.append(shade[:, None] * (base if base.ndim == 2 else base[None]))
        depths.append(tri[..., d].mean(axis=1) * ds)
    polygons, colours, depths = (np.concatenate(x) for x in (polygons, colours, depths))
    order = np.argsort(depths, kind="stable")  # far first
    ax.add_collection(
        PolyCollection(polygons[order], facecolors=np.clip(colours[order], 0, 1), edgecolors="none")
    )
    corners = polygons.reshape(-1, 2)
    pad = 0.03 * np.ptp(corners, axis=0).max()
    ax.set_xlim(corners[:, 0].min() - pad, corners[:, 0].max() + pad)
    ax.set_ylim(corners[:, 1].min() - pad, corners[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_axis_off()


def contact_sheet(path, items, views=("front", "side"), panel=2.4, columns=None):
    """Write a PNG grid: one column per item, one row per view.

    ``items`` is ``[(title, [(vertices, faces, rgb), ...]), ...]``.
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
            draw_meshes(ax, meshes, view)
            ax.set_title(f"{title} ({view})", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    plt.close(fig)
