"""Binding garments to the body so they follow its poses (linear blend skinning)."""

import igl
import numpy as np
import scipy.sparse

from lgnprep.body.anny_body import linear_blend
from lgnprep.geometry.triangles import barycentric

#: Bones kept per garment vertex.
TOP_BONES = 4


def dense_weights(bones, weights, n_bones):
    """Sparse ``(V, K)`` skinning rows as a CSR ``(V, n_bones)`` matrix."""
    rows = np.repeat(np.arange(len(bones)), bones.shape[1])
    return scipy.sparse.csr_matrix(
        (weights.ravel(), (rows, bones.ravel())), shape=(len(bones), n_bones)
    )


def top_bones(dense, k=TOP_BONES):
    """Keep the ``k`` largest weights per row and renormalise: ``(bones, weights) (N, k)``."""
    dense = np.asarray(dense.todense() if scipy.sparse.issparse(dense) else dense)
    bones = np.argsort(-dense, axis=1, kind="stable")[:, :k]
    weights = np.take_along_axis(dense, bones, axis=1)
    weights /= np.maximum(weights.sum(axis=1, keepdims=True), 1e-12)
    return bones.astype(np.int64), weights


#: Length over which transferred weights are smoothed along the cloth: ``(L / e)^2`` averaging
#: iterations for a median edge ``e`` (50 at 2 cm, 200 at 1 cm), so every resolution blends the
#: same. Measured on every synthesized variant in 7 poses: 10 iterations at 2 cm left 2,645
#: self-intersecting faces after skinning, this 1,871 (1 cm: 8,347 and 4,314), all of them
#: removed by the untangling of :mod:`lgnprep.geometry.untangle` (docs/outfits.md).
WEIGHT_SMOOTHING_M = 0.14


def smoothing_iterations(points, faces, length=WEIGHT_SMOOTHING_M):
    """Averaging iterations that blend weights over ``length`` metres of this mesh's cloth."""
    edges = np.linalg.norm(points[faces[:, [0, 1, 2]]] - points[faces[:, [1, 2, 0]]], axis=-1)
    return int(np.ceil((length / max(float(np.median(edges)), 1e-6)) ** 2))


def transfer_weights(points, faces, body, smoothing=None, step=0.5):
    """Skinning weights of a garment from the nearest body surface points, smoothed.

    Parameters
    ----------
    points : (N, 3) float64
        Garment vertices, in the body's pose.
    faces : (F, 3) int64
        Garment triangles (for smoothing along the cloth).
    body : lgnprep.body.anny_body.Body
    smoothing : int, optional
        Uniform-Laplacian smoothing iterations over the garment (weights of neighbouring cloth
        vertices blend, so a sleeve does not pick up torso bones vertex by vertex, and loose
        cloth does not fold where the body folds); default :func:`smoothing_iterations`.

    Returns
    -------
    bones : (N, K) int64
    weights : (N, K) float64
    """
    _, face_index, closest = igl.point_mesh_squared_distance(points, body.vertices, body.faces)
    tri = body.faces[face_index]  # (N, 3)
    bary = barycentric(closest, body.vertices[tri])
    body_dense = dense_weights(body.body_bones, body.body_weights, len(body.bone_labels))
    dense = np.zeros((len(points), len(body.bone_labels)))
    for k in range(3):
        dense += bary[:, k, None] * body_dense[tri[:, k]].toarray()
    used = np.flatnonzero(dense.any(axis=0))  # smooth only the bones that carry weight
    adjacency = igl.adjacency_matrix(faces).astype(np.float64)
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    average = scipy.sparse.diags(1.0 / np.maximum(degree, 1)) @ adjacency
    blended = dense[:, used]
    for _ in range(smoothing_iterations(points, faces) if smoothing is None else smoothing):
        blended = (1 - step) * blended + step * (average @ blended)
    dense[:, used] = blended
    return top_bones(dense)


def pose_garment(vertices, bones, weights, bound_body, target_body):
    """Move garment vertices bound to ``bound_body`` into ``target_body``'s pose.

    Both bodies must share a phenotype; the relative transform of each bone is
    ``T_target T_bound^-1`` (rest-to-pose transforms of :class:`~lgnprep.body.anny_body.Body`).
    """
    relative = target_body.bone_transforms @ np.linalg.inv(bound_body.bone_transforms)
    return linear_blend(vertices, bones, weights, relative)
