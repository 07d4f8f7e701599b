"""Layer 0: the anny parametric body (MakeHuman-based, CC0 assets) in lgnprep's frame.

anny is Z-up and faces -Y; lgnprep is +Y up and faces +Z. A point ``(x, y, z)`` of anny, in
metres, is ``(x, z, -y)`` here (:data:`ANNY_TO_OURS`), and every bone transform is conjugated by
the same rotation, so skinning in either frame agrees.

The model uses anny's ``anny-full`` topology: all 19,158 vertices of the MakeHuman base mesh
(the helpers MakeHuman clothes bind to) with triangulated faces. Its largest connected
component is the watertight body; the others (eyes, tongue) are dropped from the body mesh but
kept in :attr:`Body.full_vertices` for clothes fitting.
"""

import os
import sys
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from lgnprep.body.anny_targets import fast_targets
from lgnprep.body.poses import get_pose
from lgnprep.errors import LgnprepError
from lgnprep.geometry.topology import face_components

#: ``ours = ANNY_TO_OURS @ anny`` for points (rows of a rotation matrix).
ANNY_TO_OURS = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: anny's phenotype parameters, each in [0, 1] (0.5 is the average).
PHENOTYPE_LABELS = ("gender", "age", "muscle", "weight", "height", "proportions")
#: Ranges sampled by :func:`sample_phenotype`: adults of ordinary build.
PHENOTYPE_RANGES = {
    "gender": (0.0, 1.0),
    "age": (0.4, 0.7),
    "muscle": (0.3, 0.7),
    "weight": (0.3, 0.7),
    "height": (0.3, 0.7),
    "proportions": (0.35, 0.65),
}
TOPOLOGY = "anny-full"


def cache_dir():
    """lgnprep's cache folder: ``$LGNPREP_CACHE_DIR``, else ``~/.cache/lgnprep``."""
    return Path(os.environ.get("LGNPREP_CACHE_DIR", Path.home() / ".cache" / "lgnprep"))


def quiet_warp():
    """Start NVIDIA Warp (anny's skinning, newton's cloth) without its banner and CUDA notices:
    on a machine without a GPU its native start-up prints "Warp CUDA warning: Could not find or
    load the NVIDIA CUDA driver" to the process's stderr, which lgnprep's CPU runs do not need.
    Returns the warp module, or None when it is not installed."""
    try:
        import warp
    except ImportError:
        return None
    warp.config.quiet = True
    if hasattr(warp, "LOG_ERROR"):
        warp.config.log_level = warp.LOG_ERROR
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            warp.init()
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return warp


@lru_cache(maxsize=None)
def anny_model():
    """The anny model (built once per process; the first build is cached on disk)."""
    try:
        quiet_warp()
        import anny
        import anny.paths
    except ImportError as error:
        raise LgnprepError(
            f"the body model needs anny and torch: pip install 'lgnprep[body]' ({error})"
        )
    path = cache_dir() / "anny"
    anny.paths.set_anny_cache_path(path)
    first = not path.exists() or not any(path.iterdir())
    if first:
        print(
            f"lgnprep: building the anny body model for the first time (under a minute; "
            f"about 0.8 GB cached in {path}; set LGNPREP_CACHE_DIR to move it)",
            file=sys.stderr,
            flush=True,
        )
    path.mkdir(parents=True, exist_ok=True)
    if first:  # built on one thread: the same cache whoever builds it (on two, the body differed by 1e-14 m)
        import torch

        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            with fast_targets():  # anny's own target reader was 93% of the build (anny_targets)
                return anny.Anny(topology=TOPOLOGY)
        finally:
            torch.set_num_threads(threads)
    return anny.Anny(topology=TOPOLOGY)


def ensure_model_cache(log=print):
    """Build anny's disk cache in this process when it is not there yet, before any worker
    starts: each worker would otherwise build it itself, all at once, without a word. Says, once
    a minute, that it is still at it, and how long it took (38 s on this project's 2-core
    machine with :mod:`lgnprep.body.anny_targets`' reader; 288-407 s with anny's own)."""
    path = cache_dir() / "anny"
    if path.exists() and any(path.iterdir()):
        return
    from lgnprep.run.progress import Progress

    start = time.perf_counter()
    with Progress(1, "body model", log, name="anny (its first build: under a minute on 2 cores)") as progress:
        progress.working(lambda: ["building the anny body model's cache"])
        anny_model()
    log(f"  the anny body model was built and cached in {time.perf_counter() - start:.0f} s ({path})")


def load_body_model():
    """Build the anny model and its topology now (each once per process, then cached)."""
    anny_model()
    _topology()


@lru_cache(maxsize=None)
def _topology():
    """Triangles of the full mesh and the body piece's vertex indices and faces."""
    model = anny_model()
    faces = model.get_triangular_faces().cpu().numpy().astype(np.int64)
    labels = face_components(faces)
    largest = np.argmax(np.bincount(labels))
    body_faces = faces[labels == largest]
    body_vertices = np.unique(body_faces)
    remap = np.full(faces.max() + 1, -1, dtype=np.int64)
    remap[body_vertices] = np.arange(len(body_vertices))
    return faces, body_vertices, remap[body_faces]


def _conjugate(transforms):
    """anny-frame 4x4 transforms ``(..., 4, 4)`` expressed in lgnprep's frame."""
    m = np.eye(4)
    m[:3, :3] = ANNY_TO_OURS
    return m @ transforms @ m.T


def sample_phenotype(rng):
    """A phenotype drawn from :data:`PHENOTYPE_RANGES` with ``rng`` (numpy Generator)."""
    return {k: float(rng.uniform(*PHENOTYPE_RANGES[k])) for k in PHENOTYPE_LABELS}


def check_phenotype(phenotype):
    """The phenotype with defaults (0.5) filled in; unknown or out-of-range keys raise."""
    phenotype = dict(phenotype or {})
    unknown = set(phenotype) - set(PHENOTYPE_LABELS)
    if unknown:
        raise LgnprepError(
            f"unknown body parameters {sorted(unknown)} (known: {', '.join(PHENOTYPE_LABELS)})"
        )
    for key, value in phenotype.items():
        if not 0.0 <= float(value) <= 1.0:
            raise LgnprepError(f"body parameter {key}={value} outside [0, 1]")
    return {k: float(phenotype.get(k, 0.5)) for k in PHENOTYPE_LABELS}


@dataclass
class Body:
    """The anny body of one phenotype in one pose, in lgnprep's frame (metres, +Y up, +Z front).

    Attributes
    ----------
    vertices : (V, 3) float64
        The watertight body piece, posed.
    faces : (F, 3) int64
    rest_vertices : (V, 3) float64
        The same vertices in the rest (A-) pose.
    full_vertices : (19158, 3) float64
        Every vertex of the MakeHuman base mesh (helpers, eyes, tongue included), posed: the
        vertices MakeHuman clothes are fitted to.
    full_rest_vertices : (19158, 3) float64
    body_vertex_index : (V,) int64
        Index of each body vertex in the full mesh.
    bone_labels : list of str
    bone_heads : (B, 3) float64
        Posed position of each bone's head (its joint).
    bone_transforms : (B, 4, 4) float64
        Rest-to-pose transform of each bone: a rest point ``p`` bound to bone ``b`` goes to
        ``bone_transforms[b] @ [p, 1]``.
    vertex_bones : (19158, K) int64
    vertex_weights : (19158, K) float64
        Linear-blend-skinning bones and weights of every full-mesh vertex (rows sum to 1).
    """

    phenotype: dict
    pose: str
    vertices: np.ndarray
    faces: np.ndarray
    rest_vertices: np.ndarray
    full_vertices: np.ndarray
    full_rest_vertices: np.ndarray
    body_vertex_index: np.ndarray
    bone_labels: list
    bone_heads: np.ndarray
    bone_transforms: np.ndarray
    vertex_bones: np.ndarray
    vertex_weights: np.ndarray
    metadata: dict = field(default_factory=dict)

    @property
    def body_bones(self):
        """Skinning bones ``(V, K)`` of the body piece's vertices."""
        return self.vertex_bones[self.body_vertex_index]

    @property
    def body_weights(self):
        """Skinning weights ``(V, K)`` of the body piece's vertices."""
        return self.vertex_weights[self.body_vertex_index]


def _pose_tensors(model, pose, rotations=None):
    import roma
    import torch

    rotations = get_pose(pose) if rotations is None else rotations
    unknown = set(rotations) - set(model.bone_labels)
    if unknown:
        raise LgnprepError(f"pose {pose!r}: unknown bones {sorted(unknown)}")
    if not rotations:
        return None
    deltas = {}
    for bone, degrees in rotations.items():
        rotvec = torch.tensor(np.radians(degrees), dtype=torch.float64)
        delta = torch.eye(4, dtype=torch.float64)
        delta[:3, :3] = roma.rotvec_to_rotmat(rotvec)
        deltas[bone] = delta[None]
    return deltas


def make_body(phenotype=None, pose="rest", rotations=None):
    """The anny body with ``phenotype`` (dict of :data:`PHENOTYPE_LABELS`) in a named pose, or
    in ``rotations`` (``{bone: rotation vector in degrees}``, as a pose of ``poses.yaml``; then
    ``pose`` only names it: a pose between two named ones, :func:`blend_rotations`).

    Returns
    -------
    Body
    """
    import torch

    phenotype = check_phenotype(phenotype)
    model = anny_model()
    faces_full, body_index, body_faces = _topology()
    kwargs = {k: torch.tensor([v], dtype=torch.float64) for k, v in phenotype.items()}
    # one torch thread: the sums are then split the same way in every process (a worker limited
    # to one thread and a main process with all cores gave bodies differing in the last bits)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with torch.no_grad():
            posed = model(pose_parameters=_pose_tensors(model, pose, rotations), phenotype_kwargs=kwargs)
    finally:
        torch.set_num_threads(threads)
    rest_bone_poses = posed["rest_bone_poses"][0].numpy()
    bone_poses = posed["bone_poses"][0].numpy()
    transforms = _conjugate(bone_poses @ np.linalg.inv(rest_bone_poses))
    full = posed["vertices"][0].numpy() @ ANNY_TO_OURS.T
    full_rest = posed["rest_vertices"][0].numpy() @ ANNY_TO_OURS.T
    return Body(
        phenotype=phenotype,
        pose=pose,
        vertices=full[body_index].copy(),
        faces=body_faces,
        rest_vertices=full_rest[body_index].copy(),
        full_vertices=full,
        full_rest_vertices=full_rest,
        body_vertex_index=body_index,
        bone_labels=list(model.bone_labels),
        bone_heads=bone_poses[:, :3, 3] @ ANNY_TO_OURS.T,
        bone_transforms=transforms,
        vertex_bones=model.vertex_bone_indices.cpu().numpy().astype(np.int64),
        vertex_weights=model.vertex_bone_weights.cpu().numpy().astype(np.float64),
        metadata={"model": "anny", "topology": TOPOLOGY, "anny_version": _anny_version()},
    )


def blend_rotations(start, end, t):
    """The pose a fraction ``t`` of the way from pose ``start`` to pose ``end`` (named poses):
    each bone's rotation vector interpolated (a bone missing from a pose is at 0 there)."""
    a, b = get_pose(start), get_pose(end)
    return {bone: [(1.0 - t) * x + t * y for x, y in zip(a.get(bone, (0.0, 0.0, 0.0)), b.get(bone, (0.0, 0.0, 0.0)))]
            for bone in sorted(set(a) | set(b))}


def _anny_version():
    import anny

    return getattr(anny, "__version__", "unknown")


def linear_blend(points, bones, weights, transforms):
    """Linear blend skinning of rest ``points (N, 3)`` by ``bones, weights (N, K)``.

    Returns
    -------
    posed : (N, 3) float64
        ``sum_k w_k (T_{b_k} [p, 1])``.
    """
    homogeneous = np.concatenate([points, np.ones((len(points), 1))], axis=1)  # (N, 4)
    blended = np.einsum("nk,nkij->nij", weights, transforms[bones])  # (N, 4, 4)
    return np.einsum("nij,nj->ni", blended, homogeneous)[:, :3]
