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


class DistanceTree:
    """Signed distances to one fixed triangle mesh, its tree and pseudonormals built once.

    :func:`signed_distance` (libigl's ``signed_distance``) rebuilds its tree and normals on every
    call: for a mesh queried many times (an inner layer during a garment's correction) that is
    most of the cost. Here libigl's ``AABB`` is kept and queried for the closest point; the sign
    is that of ``(q - c) . n`` with ``n`` the angle-weighted pseudonormal (Baerentzen and Aanaes
    2005) of the feature ``c`` lies on: the face's normal inside it, the mean of the two face
    normals on an edge, the angle-weighted vertex normal at a vertex. Distances, faces and
    closest points are libigl's, bit for bit; signs agree with libigl's pseudonormal test
    (``tests/geometry/test_sdf.py``).
    """

    #: Barycentric coordinate below which the closest point lies on the opposite edge.
    ON_EDGE = 1e-9

    def __init__(self, vertices, faces):
        from lgnprep.geometry.topology import edge_incidence

        self.vertices, self.faces = as_mesh(vertices, faces)
        self.tree = igl.AABB()
        self.tree.init(self.vertices, self.faces)
        tri = self.vertices[self.faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        self.face_normal = cross / np.maximum(np.linalg.norm(cross, axis=1, keepdims=True), 1e-300)
        # angle-weighted vertex normals
        angles = np.empty((len(self.faces), 3))
        for k in range(3):
            u = tri[:, (k + 1) % 3] - tri[:, k]
            w = tri[:, (k + 2) % 3] - tri[:, k]
            cosine = np.einsum("ij,ij->i", u, w) / np.maximum(
                np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1), 1e-300)
            angles[:, k] = np.arccos(np.clip(cosine, -1.0, 1.0))
        vertex_normal = np.zeros_like(self.vertices)
        for k in range(3):
            np.add.at(vertex_normal, self.faces[:, k], angles[:, k, None] * self.face_normal)
        self.vertex_normal = vertex_normal / np.maximum(np.linalg.norm(vertex_normal, axis=1, keepdims=True), 1e-300)
        # edge normals: the sum of the incident faces' normals; edge_of[f, k] is the edge
        # opposite corner k of face f
        edges, _, _ = edge_incidence(self.faces)
        stride = len(self.vertices) + 1
        opposite = np.sort(self.faces[:, [[1, 2], [2, 0], [0, 1]]], axis=2)
        self.edge_of = np.searchsorted(edges[:, 0] * stride + edges[:, 1],
                                       opposite[..., 0] * stride + opposite[..., 1])
        edge_normal = np.zeros((len(edges), 3))
        for k in range(3):
            np.add.at(edge_normal, self.edge_of[:, k], self.face_normal)
        self.edge_normal = edge_normal / np.maximum(np.linalg.norm(edge_normal, axis=1, keepdims=True), 1e-300)

    def query(self, points):
        """``(signed distance (N,), face (N,), closest point (N, 3), pseudonormal (N, 3))``;
        negative inside (on the side the normals point away from)."""
        from lgnprep.geometry.triangles import barycentric

        points = as_points(points)
        order = spatial_order(points) if len(points) >= 4096 else np.arange(len(points))
        squared, face, closest = self.tree.squared_distance(self.vertices, self.faces, points[order])
        inverse = np.empty_like(order)
        inverse[order] = np.arange(len(order))
        squared, face, closest = (np.asarray(squared, np.float64).reshape(-1)[inverse],
                                  np.asarray(face, np.int64).reshape(-1)[inverse], np.asarray(closest)[inverse])
        bary = barycentric(closest, self.vertices[self.faces[face]])
        low = bary <= self.ON_EDGE
        count = low.sum(axis=1)
        normal = self.face_normal[face].copy()
        rows = np.flatnonzero(count == 1)  # on an edge: the one opposite the zero coordinate
        normal[rows] = self.edge_normal[self.edge_of[face[rows], np.argmax(low[rows], axis=1)]]
        rows = np.flatnonzero(count >= 2)  # at a vertex: the largest coordinate
        normal[rows] = self.vertex_normal[self.faces[face[rows], np.argmax(bary[rows], axis=1)]]
        sign = np.where(np.einsum("ij,ij->i", points - closest, normal) >= 0, 1.0, -1.0)
        return sign * np.sqrt(squared), face, closest, normal
