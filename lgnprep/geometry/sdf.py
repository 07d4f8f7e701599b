"""Signed distance to a watertight triangle mesh, negative inside, through libigl."""

import igl
import numpy as np

from lgnprep.geometry._validate import as_mesh, as_points
from lgnprep.geometry.winding import spatial_order


def signed_distance(vertices, faces, points, return_closest=False):
    """Signed distance from points to a closed, outward-oriented triangle mesh.

    The sign comes from libigl's angle-weighted pseudonormals, which is exact for a closed
    2-manifold (the output of :func:`lgnprep.geometry.watertight`). Negative inside, positive
    outside; trimesh's convention is the opposite.

    Parameters
    ----------
    vertices : (V, 3) float
    faces : (F, 3) int
    points : (N, 3) float
    return_closest : bool
        Also return the closest surface points.

    Returns
    -------
    sdf : (N,) float64
    closest : (N, 3) float64
        Only if ``return_closest``.
    """
    vertices, faces = as_mesh(vertices, faces)
    points = as_points(points)
    if len(points) == 0:
        empty = np.zeros(0, dtype=np.float64)
        return (empty, np.zeros((0, 3))) if return_closest else empty
    # queries in Morton order walk the tree coherently: same values, about twice as fast
    order = spatial_order(points) if len(points) >= 4096 else np.arange(len(points))
    sdf, _, closest, _ = igl.signed_distance(
        points[order], vertices, faces, igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL
    )
    values = np.empty(len(points), dtype=np.float64)
    values[order] = np.asarray(sdf, dtype=np.float64).reshape(len(points))
    if not return_closest:
        return values
    nearest = np.empty((len(points), 3), dtype=np.float64)
    nearest[order] = closest
    return values, nearest
