"""Removing a mesh's self-intersections by local relaxation.

Linear blend skinning of loose cloth made in one pose folds it through itself where the body
folds in another (the armpit with the arms down, behind a bent knee, between the legs), and a
correction that pushes a patch outwards can fold it too. Those folds are local: the faces
that intersect another face (vcglib's exact test) are found, a few rings around them are
relaxed by uniform-Laplacian smoothing of the vertex positions (everything outside the region
stays bit for bit), and the test is repeated with a region one ring wider each round until no
face intersects any other. Measured on every synthesized variant in all 7 poses (docs/outfits.md).
"""

from dataclasses import dataclass

import igl
import numpy as np
import scipy.sparse

from lgnprep.geometry.triangles import self_intersection_mask


@dataclass
class Untangled:
    vertices: np.ndarray  # (V, 3) float64
    faces_before: int  # self-intersecting faces before
    faces_after: int  # ... and after (0 unless the rounds ran out)
    rounds: int  # relaxation rounds taken
    moved_vertices: int


def neighbour_average(faces, n):
    """The uniform-Laplacian averaging operator ``(V, V)``: each row the mean of its neighbours."""
    adjacency = igl.adjacency_matrix(faces).astype(np.float64)
    if adjacency.shape[0] < n:
        adjacency.resize((n, n))
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    return scipy.sparse.diags(1.0 / np.maximum(degree, 1)) @ adjacency, adjacency


def untangle(vertices, faces, rings=2, iterations=20, max_rounds=20, mask=None, reference=None):
    """Relax ``vertices (V, 3)`` around their self-intersecting faces until there are none.

    Round ``r`` smooths ``iterations`` times the vertices within ``rings + r`` rings of a face
    that intersects another. ``mask`` (optional ``(F,) bool``) is the self-intersection mask of
    the input, if already known. ``reference`` (optional ``(V, 3)``, a fold-free shape the
    vertices were moved from, e.g. the cloth before a correction pushed it): the displacement
    from it is smoothed instead of the positions, which unfolds what the move folded without
    shrinking the cloth's own shape (smoothing positions flattens a curved region towards its
    neighbours' mean: up to 4 cm on 3 cm faces). Returns :class:`Untangled`.
    """
    vertices = np.array(vertices, dtype=np.float64, copy=True)
    faces = np.asarray(faces, dtype=np.int64)
    if reference is not None:
        reference = np.asarray(reference, dtype=np.float64)
    bad = self_intersection_mask(vertices, faces) if mask is None else mask
    before = int(bad.sum())
    if not before:
        return Untangled(vertices, 0, 0, 0, 0)
    average, adjacency = neighbour_average(faces, len(vertices))
    original = vertices.copy()
    rounds = 0
    while bad.any() and rounds < max_rounds:
        region = np.zeros(len(vertices), dtype=bool)
        region[faces[bad].ravel()] = True
        for _ in range(rings + rounds):
            region |= (adjacency @ region) > 0
        index = np.flatnonzero(region)
        field = vertices if reference is None else vertices - reference
        for _ in range(iterations):
            field[index] = 0.5 * field[index] + 0.5 * (average @ field)[index]
        if reference is not None:
            vertices = reference + field
        rounds += 1
        bad = self_intersection_mask(vertices, faces)
    moved = np.linalg.norm(vertices - original, axis=1) > 0
    return Untangled(vertices, before, int(bad.sum()), rounds, int(moved.sum()))
