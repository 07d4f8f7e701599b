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


def spatial_order(points, bits=10):
    """A permutation of ``points (N, 3)`` along a Morton (Z-order) curve over their bounds.

    Tree queries (libigl's AABB distance and fast winding numbers) on points in this order
    walk nearly the same tree nodes one after another: the same values per point, found about
    twice as fast (bench/sample_fields.py). Stable, so equal codes keep their input order."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        return np.arange(len(points))
    lo, hi = points.min(axis=0), points.max(axis=0)
    scale = (2 ** bits - 1) / np.maximum(hi - lo, 1e-30)
    cells = ((points - lo) * scale).astype(np.int64)
    code = np.zeros(len(points), dtype=np.int64)
    for bit in range(bits):
        for axis in range(3):
            code |= ((cells[:, axis] >> bit) & 1) << (3 * bit + axis)
    return np.argsort(code, kind="stable")


def in_spatial_order(evaluate, points, minimum=4096):
    """``evaluate(points)`` computed on the points in :func:`spatial_order`, returned in the
    input order (per-point results are unchanged by the order)."""
    if len(points) < minimum:
        return evaluate(points)
    order = spatial_order(points)
    result = np.empty(len(points), dtype=np.float64)
    result[order] = evaluate(points[order])
    return result


class Winding:
    """Winding numbers of one mesh at any number of query sets, its fast-winding hierarchy
    built once (libigl's ``FastWindingNumberBVH``: the same values as
    :func:`winding_number`, which rebuilds it on every call).

    Parameters
    ----------
    vertices : (V, 3) float
    faces : (F, 3) int
    exact : bool
        Exact sums instead (nothing to cache).
    """

    #: libigl's defaults for triangle soups: expansion order 2, accuracy scale 2.
    ORDER, ACCURACY = 2, 2.0

    def __init__(self, vertices, faces, exact=False):
        self.vertices, self.faces = as_mesh(vertices, faces)
        self.exact = bool(exact)
        self._tree = None

    def __call__(self, points, exact=None, accuracy=ACCURACY, reorder=True):
        """``(N,) float64`` winding numbers at ``points (N, 3)``.

        ``exact`` overrides the mesh's choice; ``accuracy``: libigl's accuracy scale of the
        fast evaluation (2: max error about 4e-3 on garments; 4: about 1.5e-4 at 4x the cost,
        measured in tests/geometry/test_winding.py); ``reorder``: query in
        :func:`spatial_order` (False for points already in a coherent order, e.g. grid nodes)."""
        points = as_points(points)
        if len(points) == 0:
            return np.zeros(0, dtype=np.float64)
        if self.exact if exact is None else exact:
            return winding_number(self.vertices, self.faces, points, exact=True)
        if self._tree is None:
            self._tree = igl.FastWindingNumberBVH()
            self._tree.init(self.vertices, self.faces, self.ORDER)

        def fast(q):
            return np.concatenate([np.asarray(self._tree.winding_number(q[start:start + DEFAULT_BATCH], accuracy),
                                              dtype=np.float64) for start in range(0, len(q), DEFAULT_BATCH)])

        return in_spatial_order(fast, points) if reorder else fast(points)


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
