"""Validation of array arguments at the public boundary of ``lgnprep.geometry``."""

import numpy as np

from lgnprep.errors import GeometryError


def as_points(points, name="points"):
    """Return ``points`` as a C-contiguous ``(N, 3) float64`` array, or raise GeometryError."""
    array = np.ascontiguousarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise GeometryError(f"{name}: expected shape (N, 3), got {array.shape}")
    if not np.isfinite(array).all():
        bad = int(np.count_nonzero(~np.isfinite(array).all(axis=1)))
        raise GeometryError(f"{name}: {bad} rows contain NaN or inf")
    return array


def as_mesh(vertices, faces):
    """Return ``(vertices (V, 3) float64, faces (F, 3) int64)`` checked for shape and range."""
    vertices = as_points(vertices, "vertices")
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise GeometryError(f"faces: expected shape (F, 3), got {faces.shape}")
    if len(faces) == 0:
        raise GeometryError("faces: mesh has no faces")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise GeometryError(
            f"faces: indices must lie in [0, {len(vertices)}), got [{faces.min()}, {faces.max()}]"
        )
    return vertices, faces
