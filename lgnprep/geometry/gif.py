"""Open-region field and Garment Indication Field (GIF) of SPEC.md."""

import numpy as np

from lgnprep.conventions import GIF_DELTA, W_H
from lgnprep.errors import GeometryError
from lgnprep.geometry.watertight import Grid, marching_cubes, refine_level_set


def open_region(w, w_h=W_H):
    """Open-region field ``h'(p) = W(p) * (W(p) - w_h)``.

    Parameters
    ----------
    w : (N,) float
        Winding numbers.
    w_h : float
        Threshold in (0.5, 1).

    Returns
    -------
    h : (N,) float64
    """
    if not 0.5 < w_h < 1.0:
        raise GeometryError(f"w_h must lie in (0.5, 1), got {w_h}")
    w = np.asarray(w, dtype=np.float64)
    return w * (w - w_h)


def gif(w, w_h=W_H, delta=GIF_DELTA):
    """Garment Indication Field ``(sign(W (W - w_h) - delta) + 1) / 2`` as 0/1.

    1 where the point belongs to the garment (near its cloth, away from its openings), 0
    elsewhere. With the defaults, GIF = 1 exactly where W > 0.7631 or W < -0.0131. The tie
    ``W (W - w_h) == delta``, where the formula gives 0.5, has measure zero and maps to 0: the
    GIF is 1 only where ``h' - delta`` is strictly positive.

    Parameters
    ----------
    w : (N,) float
        Winding numbers.
    w_h, delta : float
        Constants of SPEC.md.

    Returns
    -------
    g : (N,) uint8
    """
    return (open_region(w, w_h) - delta > 0).astype(np.uint8)


def gif_level_set(winding, bounds, resolution, w_h=W_H, delta=GIF_DELTA, mesh=None, block=8):
    """The GIF's 0.5 level set (``h'(W) = delta``) as a triangle mesh, by marching cubes.

    Parameters
    ----------
    winding : callable
        ``(N, 3) float64 -> (N,) float64`` winding numbers of the garment (e.g.
        :meth:`lgnprep.geometry.GarmentField.winding`).
    bounds : ((3,) float64, (3,) float64)
        Box of the grid, lowest and highest corner.
    resolution : int
        Grid nodes along the box's longest side (cubic cells).
    w_h, delta : float
        Constants of SPEC.md.
    mesh : (vertices, faces), optional
        The garment. Given, the grid is refined coarse to fine from cells of ``block`` cells
        (:func:`lgnprep.geometry.watertight.refine_level_set`: the field jumps only across the
        cloth) instead of evaluated at every node; the cells marching cubes meets are taken in
        the dense grid's order, so the mesh is the dense one, array for array
        (``tests/geometry/test_gif.py``), from a fraction of the winding numbers.

    Returns
    -------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    """
    import igl

    low, high = (np.asarray(b, dtype=np.float64) for b in bounds)
    step = (high - low).max() / (resolution - 1)
    shape = np.maximum(np.ceil((high - low) / step).astype(int) + 1, 2)
    if mesh is not None:
        cells = shape - 1
        grid = Grid(origin=low, spacing=float(step), shape=tuple(int(n) + 1 for n in -(-cells // block) * block))
        found, values, _ = refine_level_set(winding, lambda w: open_region(w, w_h) - delta, *mesh, grid, block)
        inside = (found < cells).all(axis=1)  # the padding beyond the dense grid is not meshed
        found, values = found[inside], values[inside]
        if len(found) == 0:
            return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
        order = np.argsort(grid.node_key(found), kind="stable")  # the dense grid's cube order
        vertices, faces, _ = marching_cubes(grid, found[order], values[order])
        return vertices, faces
    axes = [low[k] + step * np.arange(shape[k]) for k in range(3)]
    z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")  # x varies fastest, as igl wants
    grid = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    values = open_region(winding(grid), w_h) - delta
    vertices, faces = igl.marching_cubes(values, grid, int(shape[0]), int(shape[1]), int(shape[2]), 0.0)[:2]
    return np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
