"""Intersection correction from the inside out, and its verification (see ``docs/outfits.md``).

The body stays fixed. Each garment, in layer order, is pushed outside every layer it covers:
its vertices that are not yet ``clearance`` outside an inner layer move along that layer's
distance gradient until they are, and wherever an edge of the inner layer still crosses the
garment, the crossed faces move outwards too. The displacement is smoothed over the garment
(a few rings of uniform-Laplacian smoothing, the required push re-imposed after each), so the
correction is a smooth bump around each conflict and vertices farther than ``rings`` edges
from every conflict are not touched at all (bit for bit).

Penetration is measured, never assumed: :func:`lgnprep.geometry.contact.penetration` (the
contact queries live in :mod:`lgnprep.geometry.contact`).
"""

from dataclasses import dataclass

import igl
import numpy as np
import scipy.sparse

from lgnprep.geometry.contact import RememberedDistance, crossing_edges, distance_to, truly_inside

#: A vertex counts as clear once it is this fraction of the clearance outside the inner layer.
CLEAR_FRACTION = 0.9


def _distance_gradient(surface, points, step):
    """Central-difference gradient of the distance to ``surface`` at ``points (N, 3)``, and its
    norm ``(N, 1)`` (each point's value depends on that point alone).

    The correction pushes cloth along it (:func:`_towards`) with a step of about a centimetre: in
    a crease (an armpit, the crotch, behind a knee) the closest-point normal flips from one side
    to the other, while this gradient points out of the crease, so cloth pushed along it bridges
    the crease instead of bouncing between its walls."""
    offsets = np.concatenate([np.eye(3), -np.eye(3)]) * step  # (6, 3)
    probes = (points[:, None, :] + offsets[None]).reshape(-1, 3)
    d = distance_to(surface, probes)[0].reshape(len(points), 6)
    gradient = (d[:, :3] - d[:, 3:]) / (2 * step)
    return gradient, np.linalg.norm(gradient, axis=1, keepdims=True)


def _towards(gradient, norm, fallback):
    """Unit push directions: the distance gradient, or ``fallback`` (the closest-point normal)
    where the difference is degenerate (a ridge of the distance field)."""
    return np.where(norm > 0.3, gradient / np.maximum(norm, 1e-300), fallback)


def _merge(amount, direction, vertex, push, normal):
    """Keep, per vertex, the largest requested push (and its direction)."""
    if len(vertex) == 0:
        return
    order = np.lexsort((push, vertex))  # by vertex, then push ascending
    vertex, push, normal = vertex[order], push[order], normal[order]
    last = np.r_[vertex[1:] != vertex[:-1], True]  # the largest push of each vertex
    vertex, push, normal = vertex[last], push[last], normal[last]
    take = push > amount[vertex]
    amount[vertex[take]] = push[take]
    direction[vertex[take]] = normal[take]


def _smoothing_operator(faces, n):
    adjacency = igl.adjacency_matrix(faces).astype(np.float64)
    if adjacency.shape[0] < n:
        adjacency.resize((n, n))
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    return scipy.sparse.diags(1.0 / np.maximum(degree, 1)) @ adjacency


@dataclass
class Correction:
    vertices: np.ndarray
    iterations: int
    moved_vertices: int
    max_displacement_m: float
    converged: bool


def correct_layer(outer, inners, clearance, max_iterations=60, rings=6, max_step=0.01, max_total=0.08,
                  gradient_step=0.01):
    """Push garment ``outer`` (Surface) outside each Surface in ``inners`` by ``clearance`` (one
    for all, or one per inner layer).

    Only the outer layer moves, by at most ``max_step`` per iteration; a vertex that would
    move more than ``max_total`` in all stops the correction (it is fighting an inner layer
    that folds through itself, and the outfit will be rejected by its measured penetration).
    Returns a :class:`Correction`; ``converged`` is True when an iteration found nothing left
    to push.
    """
    vertices = outer.vertices.copy()
    n = len(vertices)
    average = _smoothing_operator(outer.faces, n)
    converged = False
    iterations = 0
    distances = [RememberedDistance(inner) for inner in inners]
    clearances = list(clearance) if np.ndim(clearance) else [clearance] * len(inners)
    for iterations in range(1, max_iterations + 1):
        current = outer.with_vertices(vertices)
        amount = np.zeros(n)
        direction = np.zeros((n, 3))
        for inner, distance, clearance in zip(inners, distances, clearances):
            d, covered, normal = distance(vertices)
            near = covered & (d < CLEAR_FRACTION * clearance)
            near &= (d >= 0) | truly_inside(inner, vertices, d)
            need = np.flatnonzero(near)
            # inner edges still through the garment: their crossed faces' corners are lifted too
            edge, face, location = crossing_edges(inner, current)
            corners = outer.faces[face].ravel()
            # the distance gradient once per vertex wanted by either push
            probed = np.unique(np.concatenate([need, corners]))
            gradient, norm = _distance_gradient(inner, vertices[probed], gradient_step)
            row = np.searchsorted(probed, need)
            _merge(amount, direction, need, clearance - d[need], _towards(gradient[row], norm[row], normal[need]))
            if len(edge):
                # lift the crossed face's corners off the inner layer, along its distance gradient,
                # by the clearance and the depth of the edge's end that pokes through: the end
                # on the side the face is lifted to (the other end is already below the face,
                # however deep it lies: lifting by it moved a face 1 cm for a 0.1 mm poke)
                face_normal = current.face_normals()[face]
                ends = inner.vertices[inner.edges[edge]]  # (K, 2, 3)
                row = np.searchsorted(probed, corners)
                towards = _towards(gradient[row], norm[row], np.repeat(face_normal, 3, axis=0))
                up = np.sign(np.einsum("kj,kj->k", towards.reshape(-1, 3, 3).sum(axis=1), face_normal))
                side = np.einsum("kej,kj->ke", ends - location[:, None], face_normal) * np.where(up == 0, 1.0, up)[:, None]
                depth = np.maximum(side.max(axis=1), 0.0)
                _merge(amount, direction, corners, np.repeat(clearance + depth, 3), towards)
        constrained = amount > 0
        if not constrained.any():
            converged = True
            iterations -= 1
            break
        amount = np.minimum(amount, max_step)
        displacement = amount[:, None] * direction
        for _ in range(rings):
            displacement = 0.5 * displacement + 0.5 * (average @ displacement)
            along = np.einsum("ij,ij->i", displacement[constrained], direction[constrained])
            short = np.maximum(amount[constrained] - along, 0.0)
            displacement[constrained] += short[:, None] * direction[constrained]
        vertices = vertices + displacement
        if np.linalg.norm(vertices - outer.vertices, axis=1).max() > max_total:
            break
    moved = np.linalg.norm(vertices - outer.vertices, axis=1)
    return Correction(
        vertices=vertices, iterations=iterations, moved_vertices=int((moved > 0).sum()),
        max_displacement_m=float(moved.max()) if n else 0.0, converged=converged,
    )
