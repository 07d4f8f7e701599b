"""Generalized winding numbers (Jacobson et al. 2013) of triangle meshes, through libigl."""

import igl
import numpy as np

from lgnprep.geometry._validate import as_mesh, as_points

#: Queries per libigl call. libigl rebuilds its acceleration tree on every call, so a batch is
#: large: it bounds memory, not speed.
DEFAULT_BATCH = 2_000_000


def winding_number(vertices, faces, points, exact=False, batch_size=DEFAULT_BATCH):
    """Generalized winding number of a (possibly open) triangle mesh at query points.

    W is the sum of the signed solid angles of the triangles seen from the point, over 4 pi: 1
    inside a closed, outward-oriented surface, 0 outside, 0.5 across the openings of an open one.

    Parameters
    ----------
    vertices : (V, 3) float
        Mesh vertex positions.
    faces : (F, 3) int
        Triangle vertex indices, counter-clockwise seen from outside.
    points : (N, 3) float
        Query points.
    exact : bool
        False (default): libigl's fast winding number (Barill et al. 2018; max abs error about
        4e-3 on garments). True: the exact sum over all triangles (about 10x slower).
    batch_size : int
        Queries per libigl call.

    Returns
    -------
    w : (N,) float64
        Winding number at each point.
    """
    vertices, faces = as_mesh(vertices, faces)
    points = as_points(points)
    evaluate = igl.winding_number if exact else igl.fast_winding_number
    if len(points) == 0:
        return np.zeros(0, dtype=np.float64)
    parts = [
        np.asarray(evaluate(vertices, faces, points[start : start + batch_size]), dtype=np.float64)
        for start in range(0, len(points), batch_size)
    ]
    return np.concatenate(parts).reshape(len(points))


def winding_occupancy(vertices, faces, points, exact=False, batch_size=DEFAULT_BATCH):
    """Winding occupancy ``o(p) = W(p) - 0.5``: positive inside, negative outside.

    Its zero level set is the watertight garment surface. Parameters as
    :func:`winding_number`; returns ``(N,) float64``.
    """
    return winding_number(vertices, faces, points, exact=exact, batch_size=batch_size) - 0.5


def inside_out(vertices, faces, inside_points):
    """Whether a garment's faces point into it, judged at points known to be inside it.

    Parameters
    ----------
    vertices : (V, 3) float
    faces : (F, 3) int
    inside_points : (N, 3) float
        Points that the garment encloses where it encloses anything (the body's vertices).

    Returns
    -------
    bool or None
        True if more of the points have ``W < -1/2`` than ``W > 1/2`` (an outward garment has
        ``W`` near +1 around the body, an inside-out one near -1); None if none has ``|W| > 1/2``.
    """
    w = winding_number(vertices, faces, inside_points)
    positive, negative = int(np.count_nonzero(w > 0.5)), int(np.count_nonzero(w < -0.5))
    if positive == negative == 0:
        return None
    return negative > positive
