"""Cross-sections of a garment's fields, laid out like the paper's winding-number figure."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import trimesh  # noqa: E402

from lgnprep.conventions import W_H  # noqa: E402
from lgnprep.io.atomic import atomic_path  # noqa: E402

#: Slice planes: name, normal axis, the two in-plane axes shown as (horizontal, vertical).
SLICES = (("front (z = centre)", 2, (0, 1)), ("side (x = centre)", 0, (2, 1)))


def slice_grid(vertices, axis, plane_axes, samples=220, margin=0.15):
    """Points on an axis-aligned plane through the mesh's bounding-box centre.

    Returns
    -------
    points : (samples_v, samples_h, 3) float64
    extent : tuple
        ``(left, right, bottom, top)`` in metres, for ``imshow``.
    """
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    pad = margin * (hi - lo).max()
    lo, hi = lo - pad, hi + pad
    h_axis, v_axis = plane_axes
    scale = (hi[h_axis] - lo[h_axis]) / (hi[v_axis] - lo[v_axis])
    n_v = samples
    n_h = max(16, int(round(samples * scale)))
    hs = np.linspace(lo[h_axis], hi[h_axis], n_h)
    vs = np.linspace(hi[v_axis], lo[v_axis], n_v)
    points = np.zeros((n_v, n_h, 3))
    points[..., axis] = (lo[axis] + hi[axis]) / 2
    points[..., h_axis] = hs[None, :]
    points[..., v_axis] = vs[:, None]
    return points, (hs[0], hs[-1], vs[-1], vs[0])


def fields_figure(field, path, samples=220, w_h=W_H):
    """Write a PNG of W, W - 0.5, W (W - w_h) and the GIF on two cross-sections.

    The garment's cloth (black) and its watertight surface (white, dashed) are drawn over each
    panel where the plane cuts them.

    Parameters
    ----------
    field : lgnprep.geometry.GarmentField
    path : str or Path
        Output PNG.
    samples : int
        Pixels along the vertical side of each panel.
    """
    cloth = trimesh.Trimesh(field.vertices, field.faces, process=False)
    closed = trimesh.Trimesh(*field.watertight_mesh, process=False)
    panels = [
        ("W", lambda w: w, "RdBu_r", (-0.25, 1.25), 0.5),
        ("W - 0.5 (occupancy)", lambda w: w - 0.5, "RdBu_r", (-0.75, 0.75), 0.0),
        (f"W (W - {w_h:g})", lambda w: w * (w - w_h), "PuOr_r", (-0.15, 0.15), field.delta),
        ("GIF", None, "Greys", (0, 1), None),
    ]
    fig, axes = plt.subplots(len(SLICES), len(panels), figsize=(4.2 * len(panels), 4.6 * len(SLICES)))
    for row, (title, axis, plane_axes) in enumerate(SLICES):
        points, extent = slice_grid(field.vertices, axis, plane_axes, samples)
        w = field.winding(points.reshape(-1, 3)).reshape(points.shape[:2])
        gif = field.gif(points.reshape(-1, 3)).reshape(points.shape[:2])
        origin = points[0, 0].copy()
        normal = np.eye(3)[axis]
        for col, (name, transform, cmap, limits, level) in enumerate(panels):
            ax = axes[row, col]
            image = gif if transform is None else transform(w)
            shown = ax.imshow(image, extent=extent, cmap=cmap, vmin=limits[0], vmax=limits[1])
            if level is not None:
                ax.contour(
                    image, levels=[level], colors="tab:green", linewidths=0.8,
                    extent=extent, origin="upper",
                )
            for mesh, style in ((cloth, dict(color="k", lw=1.4)), (closed, dict(color="w", lw=0.8, ls="--"))):
                section = mesh.section(plane_origin=origin, plane_normal=normal)
                if section is None:
                    continue
                for segment in section.discrete:
                    ax.plot(segment[:, plane_axes[0]], segment[:, plane_axes[1]], **style)
            ax.set_title(f"{name} — {title}", fontsize=9)
            ax.set_xlabel("xyz"[plane_axes[0]] + " (m)")
            ax.set_ylabel("xyz"[plane_axes[1]] + " (m)")
            ax.set_aspect("equal")
            fig.colorbar(shown, ax=ax, fraction=0.046, pad=0.02)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)
