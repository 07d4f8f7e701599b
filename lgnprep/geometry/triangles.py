"""Per-triangle facts: barycentric coordinates, self-intersections."""

import numpy as np


def barycentric(points, triangles):
    """Barycentric coordinates ``(N, 3)`` of ``points (N, 3)`` in ``triangles (N, 3, 3)``,
    clipped to [0, 1] (points are expected on or near their triangle)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    v0, v1, v2 = b - a, c - a, points - a
    d00, d01, d11 = (np.einsum("ij,ij->i", x, y) for x, y in ((v0, v0), (v0, v1), (v1, v1)))
    d20, d21 = np.einsum("ij,ij->i", v2, v0), np.einsum("ij,ij->i", v2, v1)
    denominator = np.where(np.abs(d00 * d11 - d01 * d01) > 0, d00 * d11 - d01 * d01, 1.0)
    v = (d11 * d20 - d01 * d21) / denominator
    w = (d00 * d21 - d01 * d20) / denominator
    return np.clip(np.stack([1 - v - w, v, w], axis=1), 0.0, 1.0)


def self_intersection_mask(vertices, faces):
    """``(F,) bool``: the faces that intersect another face of the same mesh (vcglib's exact
    triangle-triangle test, through pymeshlab; faces sharing a vertex or an edge only touch)."""
    import pymeshlab

    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(np.asarray(vertices, dtype=np.float64), np.asarray(faces).astype(np.int32)))
    meshes.apply_filter("compute_selection_by_self_intersections_per_face")
    return meshes.current_mesh().face_selection_array().astype(bool)


def self_intersecting_faces(vertices, faces):
    """Number of faces that intersect another face of the mesh (:func:`self_intersection_mask`)."""
    return int(np.count_nonzero(self_intersection_mask(vertices, faces)))

