"""Signed distance to a watertight triangle mesh, negative inside, through libigl."""

import igl
import numba
import numpy as np

from lgnprep.geometry._validate import as_mesh, as_points
from lgnprep.geometry.winding import spatial_order


def signed_distance(vertices, faces, points, return_closest=False):
    """Signed distance from points to a closed, outward-oriented triangle mesh.

    The sign comes from the angle-weighted pseudonormal of the closest feature, which is exact
    for a closed 2-manifold (the output of :func:`lgnprep.geometry.watertight`); distances and
    closest points are libigl's (its ``AABB``), signs those of libigl's ``signed_distance``
    (:class:`DistanceTree`: its build is 1.3x cheaper than libigl's per-call tree and
    normals). Negative inside, positive outside; trimesh's convention is the opposite.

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
    values, _, closest, _ = DistanceTree(vertices, faces).query(points)
    return (values, closest) if return_closest else values


@numba.njit(cache=True, nogil=True)
def _unit(x, y, z):
    length = max(np.sqrt(x * x + y * y + z * z), 1e-300)
    return x / length, y / length, z / length


@numba.njit(cache=True, nogil=True)
def _normals(vertices, faces):
    """Unit face normals, unit angle-weighted vertex normals and the faces around each vertex
    (``incident[start[v]:start[v + 1]]``)."""
    n_faces, n_vertices = faces.shape[0], vertices.shape[0]
    face_normal = np.empty((n_faces, 3))
    vertex_normal = np.zeros((n_vertices, 3))
    count = np.zeros(n_vertices + 1, np.int64)
    for f in range(n_faces):
        i, j, k = faces[f, 0], faces[f, 1], faces[f, 2]
        ux, uy, uz = vertices[j, 0] - vertices[i, 0], vertices[j, 1] - vertices[i, 1], vertices[j, 2] - vertices[i, 2]
        wx, wy, wz = vertices[k, 0] - vertices[i, 0], vertices[k, 1] - vertices[i, 1], vertices[k, 2] - vertices[i, 2]
        nx, ny, nz = _unit(uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx)
        face_normal[f, 0], face_normal[f, 1], face_normal[f, 2] = nx, ny, nz
        for corner in range(3):
            o, p, q = faces[f, corner], faces[f, (corner + 1) % 3], faces[f, (corner + 2) % 3]
            ax, ay, az = vertices[p, 0] - vertices[o, 0], vertices[p, 1] - vertices[o, 1], vertices[p, 2] - vertices[o, 2]
            bx, by, bz = vertices[q, 0] - vertices[o, 0], vertices[q, 1] - vertices[o, 1], vertices[q, 2] - vertices[o, 2]
            length = np.sqrt(ax * ax + ay * ay + az * az) * np.sqrt(bx * bx + by * by + bz * bz)
            angle = np.arccos(min(max((ax * bx + ay * by + az * bz) / max(length, 1e-300), -1.0), 1.0))
            vertex_normal[o, 0] += angle * nx
            vertex_normal[o, 1] += angle * ny
            vertex_normal[o, 2] += angle * nz
            count[o + 1] += 1
    for v in range(n_vertices):
        vertex_normal[v, 0], vertex_normal[v, 1], vertex_normal[v, 2] = _unit(
            vertex_normal[v, 0], vertex_normal[v, 1], vertex_normal[v, 2])
    start = np.cumsum(count)
    fill = start[:-1].copy()
    incident = np.empty(3 * n_faces, np.int64)
    for f in range(n_faces):
        for corner in range(3):
            incident[fill[faces[f, corner]]] = f
            fill[faces[f, corner]] += 1
    return face_normal, vertex_normal, start, incident


@numba.njit(cache=True, nogil=True)
def _pseudonormal_sign(points, closest, face, vertices, faces, face_normal, vertex_normal, start, incident,
                       on_edge, sign, normal):
    """Per query: the pseudonormal of the feature its closest point lies on (the face inside
    it, the sum of the normals of the faces sharing the edge on an edge, the vertex normal at a
    vertex, by barycentric coordinates at most ``on_edge``) and the sign of ``(q - c) . n``."""
    for i in range(points.shape[0]):
        f = face[i]
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        v0x, v0y, v0z = vertices[b, 0] - vertices[a, 0], vertices[b, 1] - vertices[a, 1], vertices[b, 2] - vertices[a, 2]
        v1x, v1y, v1z = vertices[c, 0] - vertices[a, 0], vertices[c, 1] - vertices[a, 1], vertices[c, 2] - vertices[a, 2]
        v2x, v2y, v2z = closest[i, 0] - vertices[a, 0], closest[i, 1] - vertices[a, 1], closest[i, 2] - vertices[a, 2]
        d00 = v0x * v0x + v0y * v0y + v0z * v0z
        d01 = v0x * v1x + v0y * v1y + v0z * v1z
        d11 = v1x * v1x + v1y * v1y + v1z * v1z
        d20 = v2x * v0x + v2y * v0y + v2z * v0z
        d21 = v2x * v1x + v2y * v1y + v2z * v1z
        denominator = d00 * d11 - d01 * d01
        if not abs(denominator) > 0:
            denominator = 1.0
        y = (d11 * d20 - d01 * d21) / denominator
        z = (d00 * d21 - d01 * d20) / denominator
        b0, b1, b2 = min(max(1 - y - z, 0.0), 1.0), min(max(y, 0.0), 1.0), min(max(z, 0.0), 1.0)
        low = (b0 <= on_edge) + (b1 <= on_edge) + (b2 <= on_edge)
        if low == 0:
            nx, ny, nz = face_normal[f, 0], face_normal[f, 1], face_normal[f, 2]
        elif low == 1:  # on the edge opposite the zero coordinate: every face sharing it
            zero = 0 if b0 <= on_edge else (1 if b1 <= on_edge else 2)
            p, q = faces[f, (zero + 1) % 3], faces[f, (zero + 2) % 3]
            nx = ny = nz = 0.0
            for j in range(start[p], start[p + 1]):
                g = incident[j]
                if faces[g, 0] == q or faces[g, 1] == q or faces[g, 2] == q:
                    nx += face_normal[g, 0]
                    ny += face_normal[g, 1]
                    nz += face_normal[g, 2]
            nx, ny, nz = _unit(nx, ny, nz)
        else:  # at the vertex of the largest coordinate (the first of equal ones)
            largest = 0 if (b0 >= b1 and b0 >= b2) else (1 if b1 >= b2 else 2)
            v = faces[f, largest]
            nx, ny, nz = vertex_normal[v, 0], vertex_normal[v, 1], vertex_normal[v, 2]
        normal[i, 0], normal[i, 1], normal[i, 2] = nx, ny, nz
        dot = (points[i, 0] - closest[i, 0]) * nx + (points[i, 1] - closest[i, 1]) * ny + (points[i, 2] - closest[i, 2]) * nz
        sign[i] = 1.0 if dot >= 0 else -1.0


class DistanceTree:
    """Signed distances to one fixed triangle mesh, its tree and pseudonormals built once.

    :func:`signed_distance` (libigl's ``signed_distance``) rebuilds its tree and normals on every
    call: for a mesh queried many times (an inner layer during a garment's correction) that is
    most of the cost. Here libigl's ``AABB`` is kept and queried for the closest point; the sign
    is that of ``(q - c) . n`` with ``n`` the angle-weighted pseudonormal (Baerentzen and Aanaes
    2005) of the feature ``c`` lies on: the face's normal inside it, the sum of the normals of
    the faces sharing an edge on it, the angle-weighted vertex normal at a vertex (compiled:
    ``_normals``, ``_pseudonormal_sign``). Distances, faces and closest points are libigl's,
    bit for bit; signs agree with libigl's pseudonormal test (``tests/geometry/test_sdf.py``).
    """

    #: Barycentric coordinate below which the closest point lies on the opposite edge.
    ON_EDGE = 1e-9

    def __init__(self, vertices, faces):
        self.vertices, self.faces = as_mesh(vertices, faces)
        self.tree = igl.AABB()
        self.tree.init(self.vertices, self.faces)
        self.face_normal, self.vertex_normal, self._start, self._incident = _normals(self.vertices, self.faces)

    def query(self, points):
        """``(signed distance (N,), face (N,), closest point (N, 3), pseudonormal (N, 3))``;
        negative inside (on the side the normals point away from)."""
        points = as_points(points)
        order = spatial_order(points) if len(points) >= 4096 else np.arange(len(points))
        squared, face, closest = self.tree.squared_distance(self.vertices, self.faces, points[order])
        inverse = np.empty_like(order)
        inverse[order] = np.arange(len(order))
        squared, face, closest = (np.asarray(squared, np.float64).reshape(-1)[inverse],
                                  np.asarray(face, np.int64).reshape(-1)[inverse],
                                  np.ascontiguousarray(np.asarray(closest, np.float64)[inverse]))
        sign = np.empty(len(points))
        normal = np.empty((len(points), 3))
        _pseudonormal_sign(points, closest, face, self.vertices, self.faces, self.face_normal, self.vertex_normal,
                           self._start, self._incident, self.ON_EDGE, sign, normal)
        return sign * np.sqrt(squared), face, closest, normal
