"""Random points on meshes: area-uniform on triangles, length-uniform on boundary edges."""

import numpy as np

from lgnprep.errors import GeometryError
from lgnprep.geometry.topology import boundary_edges


def area_sample(vertices, faces, count, rng):
    """Area-uniform points on a triangle mesh and the unit normals of their faces.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    count : int
    rng : numpy.random.Generator

    Returns
    -------
    points : (count, 3) float64
    normals : (count, 3) float64
    """
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(cross, axis=1)
    if area.sum() <= 0:
        raise GeometryError("cannot sample a surface of zero area")
    face = np.searchsorted(np.cumsum(area) / area.sum(), rng.random(count), side="right")
    face = np.minimum(face, len(faces) - 1)
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[face]
    points = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    normals = cross[face] / area[face, None]
    return points, normals


def boundary_sample(vertices, faces, count, rng):
    """``(count, 3) float64`` points uniform by length along a mesh's boundary edges
    (``(0, 3)`` for a closed mesh)."""
    boundary = boundary_edges(faces)
    if len(boundary) == 0:
        return np.zeros((0, 3))
    a, b = vertices[boundary[:, 0]], vertices[boundary[:, 1]]
    length = np.linalg.norm(b - a, axis=1)
    edge = np.minimum(np.searchsorted(np.cumsum(length) / length.sum(), rng.random(count), side="right"),
                      len(boundary) - 1)
    t = rng.random(count)[:, None]
    return a[edge] + t * (b[edge] - a[edge])
