"""newton's ``SolverStyle3D`` run on one or more scenes: cloth pieces on a body.

A scene is a body (a triangle mesh: static, or moving through given frames first, as a body
moves from one pose into another: :attr:`Scene.body_motion`) with the cloth that hangs on it: one garment (the
library's drape, :mod:`lgnprep.garments.drape`) or every garment of an outfit
(:mod:`lgnprep.outfits.layered`). All the cloth of one newton model collides with itself
(Style3D's vertex-face and edge-edge contacts), so the garments of one scene rest on one another
as cloth; each piece keeps its own flat panels as its rest shape. Scenes after the first are
moved apart along x before they are simulated and moved back after, so that they share one
model's kernel launches (Style3D's cost on the CPU is about constant per substep, whatever the
cloth's size: docs/garments.md) without touching each other.

A scene stops once :attr:`DrapeSettings.settle_fraction` of its free vertices move slower than
:attr:`DrapeSettings.settle_speed` (after at least ``min_seconds``), or at ``max_seconds``:
a settled scene is frozen where it settled (its particles put back there after every frame,
their velocities zeroed) while the others go on, so that it ends about as it would have alone,
and the model stops when every scene has. The scenes still share one linear solve (Style3D's conjugate gradients
take their step sizes over all the particles), so a scene's result depends a little on its
companions: callers keep the companions the same from run to run (a batch is planned from the
whole list of work, never from what is left of it). :func:`at_rest` is the check of a result that does not trust the
simulation's own report: it starts the cloth again from the returned shape, at rest, and
measures how fast it moves off it.
"""

import os
import time
from dataclasses import dataclass

import numpy as np

from lgnprep.errors import LgnprepError


@dataclass(frozen=True)
class Cloth:
    """One piece of cloth: its start shape, faces, flat panels (the rest shape) and the
    vertices held in place. An edge whose two faces lie on different panels is a seam, a
    hinge, unless the pattern lays its faces flat one by one (:func:`laid_face_by_face`)."""

    vertices: np.ndarray  # (V, 3) float64, metres
    faces: np.ndarray  # (F, 3) int64
    pattern: np.ndarray  # (F, 3, 2) float64: flat panel coordinates of each face corner
    pinned: np.ndarray  # (P,) int64: vertices held where they are (a skirt's waist), possibly none


@dataclass(frozen=True)
class Scene:
    """Cloth on one body: static, or moving for the first frames (``body_motion``)."""

    cloths: tuple  # of Cloth
    body_vertices: np.ndarray  # (B, 3) float64: where the body is (after its motion)
    body_faces: np.ndarray  # (G, 3) int64
    #: ``(K, B, 3)``: the body's vertices in each of the first K frames (a kinematic body: a
    #: mesh shape moved and refitted every frame, its velocity given to the contacts' friction;
    #: pinned cloth vertices follow the body point under them), then ``body_vertices``. None: static.
    body_motion: np.ndarray = None

    @property
    def motion_frames(self):
        return 0 if self.body_motion is None else len(self.body_motion)


def import_engine():
    """newton and warp, quietly, with warp's timers off."""
    from lgnprep.body.anny_body import quiet_warp

    wp = quiet_warp()
    if wp is None:
        raise LgnprepError("draping needs newton and warp-lang (pip install 'lgnprep[cloth]')")
    wp.ScopedTimer.enabled = False  # Style3D times its set-up and prints the line on stdout
    try:
        import newton
        from newton.solvers import style3d
    except ImportError:
        raise LgnprepError("draping needs newton (pip install 'lgnprep[cloth]')") from None
    return wp, newton, style3d


def engine_version():
    """``"newton X / warp Y"``, or an error naming what to install."""
    try:
        from importlib.metadata import version

        return f"newton {version('newton')} / warp {version('warp-lang')}"
    except Exception as error:  # noqa: BLE001 - any metadata failure means: not installed
        raise LgnprepError(f"draping needs newton (pip install 'lgnprep[cloth]'): {error}") from None


def panel_points(pattern):
    """``(points (P, 2), indices (F * 3,))``: the pattern's distinct corners per panel."""
    corners = pattern.reshape(-1, 2)
    points, indices = np.unique(corners, axis=0, return_inverse=True)
    return points, indices.reshape(-1)


def pattern_panels(pattern):
    """``(F,) int64``: the panel of each face (faces that share a flat corner are one panel)."""
    import scipy.sparse
    import scipy.sparse.csgraph

    _, indices = panel_points(pattern)
    faces = len(pattern)
    incidence = scipy.sparse.coo_matrix((np.ones(3 * faces), (np.repeat(np.arange(faces), 3), indices)),
                                        shape=(faces, indices.max() + 1)).tocsr()
    _, labels = scipy.sparse.csgraph.connected_components(incidence @ incidence.T, directed=False)
    return labels.astype(np.int64)


def laid_face_by_face(pattern):
    """Whether a pattern lays its faces flat one by one (an imported garment's own shape,
    :func:`lgnprep.garments.fit.own_shape_pattern`) rather than in sewn panels: more than half as
    many panels as faces. Such a cloth has no seams: every edge bends as cloth does, in the
    library's drape and in an outfit's alike."""
    return pattern_panels(pattern).max() + 1 > len(pattern) // 2


def seam_edges(edge_indices, faces, panel_indices):
    """``(E,) bool``: the bending stencils (newton's ``edge_indices`` rows: the two opposite
    vertices, then the edge's two) whose triangles lie on different panels: the seams."""
    corners = {}
    for face, (a, b, c) in enumerate(faces):
        for k, vertex in enumerate((a, b, c)):
            corners[face, int(vertex)] = int(panel_indices[3 * face + k])
    by_vertices = {tuple(sorted(map(int, f))): i for i, f in enumerate(faces)}
    seams = np.zeros(len(edge_indices), bool)
    for e, (o0, o1, v0, v1) in enumerate(np.asarray(edge_indices, np.int64)):
        if o0 < 0 or o1 < 0:
            continue
        f0, f1 = by_vertices[tuple(sorted((o0, v0, v1)))], by_vertices[tuple(sorted((o1, v0, v1)))]
        seams[e] = corners[f0, v0] != corners[f1, v0] or corners[f0, v1] != corners[f1, v1]
    return seams


def _pitch(scenes):
    """How far apart (m, along x) the scenes are laid: the widest scene and a metre."""
    widths = [np.ptp(np.concatenate([s.body_vertices] + [c.vertices for c in s.cloths])[:, 0]) for s in scenes]
    return float(np.ceil(max(widths) + 1.0))


class _Model:
    """The newton model of some scenes, laid apart, with what the stepping loop needs."""

    def __init__(self, scenes, settings, device):
        wp, newton, style3d = import_engine()
        self.wp, self.newton = wp, newton
        self.scenes = scenes
        pitch = _pitch(scenes) if len(scenes) > 1 else 0.0
        self.offsets = [np.array([k * pitch, 0.0, 0.0]) for k in range(len(scenes))]
        vertices, faces, points, indices, pinned, owner, sewn = [], [], [], [], [], [], []
        start_vertex = start_point = 0
        for k, (scene, offset) in enumerate(zip(scenes, self.offsets)):
            for cloth in scene.cloths:
                cloth_points, cloth_indices = panel_points(cloth.pattern)
                vertices.append(np.asarray(cloth.vertices, np.float64) + offset)
                faces.append(np.asarray(cloth.faces, np.int64) + start_vertex)
                points.append(cloth_points)
                indices.append(cloth_indices + start_point)
                pinned.append(np.asarray(cloth.pinned, np.int64) + start_vertex)
                owner.append(np.full(len(cloth.vertices), k))
                sewn.append(np.full(len(cloth.vertices), not laid_face_by_face(cloth.pattern)))
                start_vertex += len(cloth.vertices)
                start_point += len(cloth_points)
        self.vertices = np.concatenate(vertices)
        self.faces = np.concatenate(faces)
        self.pinned = np.concatenate(pinned)
        self.owner = np.concatenate(owner)  # (V,) the scene of each vertex
        panel_indices = np.concatenate(indices)
        builder = newton.ModelBuilder(up_axis=newton.Axis.Y)
        newton.solvers.SolverStyle3D.register_custom_attributes(builder)
        style3d.add_cloth_mesh(
            builder, pos=wp.vec3(0.0, 0.0, 0.0), rot=wp.quat_identity(), vel=wp.vec3(0.0, 0.0, 0.0),
            vertices=self.vertices.tolist(), indices=self.faces.reshape(-1).tolist(),
            panel_verts=np.concatenate(points).tolist(), panel_indices=panel_indices.tolist(),
            density=settings.density, scale=1.0, particle_radius=settings.particle_radius,
            tri_aniso_ke=wp.vec3(*settings.stretch_ke), edge_aniso_ke=wp.vec3(*settings.bend_ke))
        self.body_meshes = []
        for scene, offset in zip(scenes, self.offsets):
            first = scene.body_vertices if scene.body_motion is None else scene.body_motion[0]
            mesh = newton.Mesh(np.asarray(first + offset, np.float32), np.asarray(scene.body_faces, np.int32).reshape(-1))
            self.body_meshes.append(mesh)
            builder.add_shape_mesh(body=-1, mesh=mesh)
        model = builder.finalize(device=device)
        self._prepare_motion(model)
        # A seam is a hinge: Style3D's bending stencil takes its rest shape from the panels, and
        # across a seam the two triangles lie on different panels (their stencil mixes two flat
        # layouts), so seams bend freely. With them stiff, side seams stood out as fins.
        edges = model.edge_indices.numpy()
        self.seams = seam_edges(edges, self.faces, panel_indices) & np.concatenate(sewn)[edges[:, 2]]
        bending = model.edge_bending_properties.numpy()
        bending[self.seams] = 0.0
        model.edge_bending_properties = wp.array(bending, dtype=model.edge_bending_properties.dtype, device=device)
        if len(self.pinned):
            flags = model.particle_flags.numpy()
            flags[self.pinned] &= ~newton.ParticleFlags.ACTIVE
            model.particle_flags = wp.array(flags, device=device)
        model.soft_contact_ke = settings.contact_ke
        model.soft_contact_kd = settings.contact_kd
        model.soft_contact_mu = settings.friction
        model.set_gravity((0.0, -9.81, 0.0))
        self.model = model
        self.solver = newton.solvers.SolverStyle3D(
            model=model, config=newton.solvers.SolverStyle3D.Config(iterations=settings.iterations,
                                                                linear_iterations=settings.linear_iterations))
        self.state, self.scratch = model.state(), model.state()
        self.control = model.control()
        self.pipeline = newton.CollisionPipeline(model)
        self.contacts = self.pipeline.contacts()
        self.held = self.held_q = None  # the particles of frozen scenes and where they are held
        self.free = np.ones(len(self.vertices), dtype=bool)
        self.free[self.pinned] = False
        self.settings = settings

    def _prepare_motion(self, model):
        """For scenes whose body moves: the shape's bounds widened to hold the body in every
        frame (newton culls contacts by the bounds it computed from the first), and each pinned
        vertex bound to its closest body point (face, barycentric, offset) to follow it."""
        self.motion = {}
        if not any(scene.body_motion is not None for scene in self.scenes):
            return
        import igl

        from lgnprep.geometry.triangles import barycentric

        lower = model.shape_collision_aabb_lower.numpy()
        upper = model.shape_collision_aabb_upper.numpy()
        for k, (scene, offset) in enumerate(zip(self.scenes, self.offsets)):
            if scene.body_motion is None:
                continue
            path = np.concatenate([np.asarray(scene.body_motion, np.float64), scene.body_vertices[None]]) + offset
            margin = lower[k] - path[0].min(axis=0)  # newton's own margin about the first frame
            lower[k] = path.min(axis=(0, 1)) + margin
            upper[k] = path.max(axis=(0, 1)) - margin
            held = self.pinned[self.owner[self.pinned] == k]
            binding = None
            if len(held):
                points = self.vertices[held]
                _, face, closest = igl.point_mesh_squared_distance(points, path[0], scene.body_faces)
                corners = scene.body_faces[face]
                binding = (held, corners, barycentric(closest, path[0][corners]), points - closest)
            self.motion[k] = (path, binding)
        model.shape_collision_aabb_lower.assign(lower)
        model.shape_collision_aabb_upper.assign(upper)

    def move_bodies(self, frame):
        """Put every moving body where it is in ``frame`` (from 0; its path's last entry is where
        it stays), with the velocity it moved at to get there, and its pinned cloth vertices on it."""
        fps = self.settings.fps
        for k, (path, binding) in self.motion.items():
            last = len(path) - 1
            if frame > last + 1:
                continue
            now = path[min(frame, last)]
            if 1 <= frame <= last:
                velocity = (now - path[frame - 1]) * fps
            else:
                velocity = np.zeros_like(now)
            mesh = self.body_meshes[k].mesh
            mesh.points.assign(now.astype(np.float32))
            mesh.velocities.assign(velocity.astype(np.float32))
            mesh.refit()
            if binding is not None:
                held, corners, weights, offset = binding
                q, qd = self.state.particle_q.numpy(), self.state.particle_qd.numpy()
                q[held] = np.einsum("nk,nkd->nd", weights, now[corners]) + offset
                qd[held] = np.einsum("nk,nkd->nd", weights, velocity[corners])
                self.state.particle_q.assign(q)
                self.state.particle_qd.assign(qd)

    def frame(self, damping=None, number=None):
        """One frame: the moving bodies moved (``number``: this frame's, from 0), collision
        detection once, then the substeps, then the air's damping (``damping`` 1/s, default the
        settings' ``air_damping``). (Moved and collided a substep at a time instead, the garments'
        carry into the rest pose cost 3x as much, the whole pose 1.4x, and a long sleeve still
        ended 20 mm in the forearm.)"""
        settings = self.settings
        damping = settings.air_damping if damping is None else damping
        dt = 1.0 / settings.fps / settings.substeps
        if number is not None and self.motion:
            self.move_bodies(number)
        self.pipeline.collide(self.state, self.contacts)
        for _ in range(settings.substeps):
            self.state.clear_forces()
            self.solver.step(self.state, self.scratch, self.control, self.contacts, dt)
            self.state, self.scratch = self.scratch, self.state
        if damping:
            velocities = self.state.particle_qd.numpy() * np.exp(-damping / settings.fps)
            self.state.particle_qd.assign(velocities.astype(np.float32))
        self._hold()

    def freeze(self, scenes):
        """Hold the particles of ``scenes`` (indices) where they are now, at rest: after every
        later frame they are put back and their velocities zeroed. (Made inactive instead, with
        Style3D's particle flags, a batch diverged within frames.)"""
        held = np.isin(self.owner, scenes)
        self.held = held if self.held is None else (self.held | held)
        self.held_q = self.state.particle_q.numpy().copy()
        self._hold()

    def _hold(self):
        if self.held is None:
            return
        q = self.state.particle_q.numpy()
        q[self.held] = self.held_q[self.held]
        self.state.particle_q.assign(q)
        qd = self.state.particle_qd.numpy()
        qd[self.held] = 0.0
        self.state.particle_qd.assign(qd)

    def speeds(self):
        """``(V,)`` speed of every vertex (m/s); an error if the simulation diverged."""
        speed = np.linalg.norm(self.state.particle_qd.numpy(), axis=1)
        if not np.isfinite(speed).all():
            raise LgnprepError("the cloth simulation diverged (non-finite velocities)")
        return speed

    def slow_fractions(self, speed):
        """Per scene, the share of its free vertices slower than the settle speed."""
        slow = speed < self.settings.settle_speed
        return [float(np.mean(slow[self.free & (self.owner == k)])) if (self.free & (self.owner == k)).any() else 1.0
                for k in range(len(self.scenes))]

    def positions(self):
        """Per scene, per cloth, its vertices (moved back to where the scene was given)."""
        q = self.state.particle_q.numpy().astype(np.float64)
        if not np.isfinite(q).all():
            raise LgnprepError("the cloth simulation diverged (non-finite positions)")
        result, start = [], 0
        for scene, offset in zip(self.scenes, self.offsets):
            pieces = []
            for cloth in scene.cloths:
                pieces.append(q[start:start + len(cloth.vertices)] - offset)
                start += len(cloth.vertices)
            result.append(pieces)
        return result


#: No relaxation: the library's drapes start from a cut that is near its rest shape.
NO_RELAX = (0.0, 0.0)


def simulate_scenes(scenes, settings, log=None, relax=NO_RELAX):
    """Drape every scene; returns ``(vertices per scene per cloth, report per scene)``.

    Parameters
    ----------
    scenes : list of Scene
    settings : lgnprep.garments.drape.DrapeSettings
    log : callable, optional
        Told of the progress every half simulated second.
    relax : (float, float)
        ``(seconds, damping 1/s)``: for the first ``seconds`` the velocities decay at ``damping``
        instead of the air's. A start far from its rest shape (a garment skinned to another
        pose, stretched at the armpits and between the legs) then springs back slowly enough for
        the contacts to hold (at the air's damping a skirt's hem swung through a leg).
    """
    device = os.environ.get("LGNPREP_DRAPE_DEVICE", "cpu")
    start = time.perf_counter()
    model = _Model(scenes, settings, device)
    setup = time.perf_counter() - start
    frames = 0
    max_frames = int(round(settings.max_seconds * settings.fps))
    min_frames = int(round(settings.min_seconds * settings.fps))
    relax_frames = int(round(relax[0] * settings.fps))
    # a moving body's scene settles only after its motion (and a tenth of a second more)
    moving = max(scene.motion_frames for scene in scenes)
    if moving:
        min_frames = max(min_frames, moving + settings.fps // 10)
        max_frames += moving
    stopped = [None] * len(scenes)  # per scene: (frame it settled at, its speeds then)
    while frames < max_frames:
        model.frame(relax[1] if frames < relax_frames else None, number=frames)
        frames += 1
        if frames >= min_frames and frames % 5 == 0:
            speed = model.speeds()
            slow = model.slow_fractions(speed)
            if log and frames % 30 == 0:
                going = [f for f, done in zip(slow, stopped) if done is None]
                log(f"    drape {frames / settings.fps:.2f} s simulated: {min(going) * 100:.1f}% settled"
                    + (f" (the slowest of {len(going)} scenes)" if len(going) > 1 else ""))
            newly = [k for k, fraction in enumerate(slow)
                     if stopped[k] is None and fraction >= settings.settle_fraction]
            for k in newly:
                stopped[k] = (frames, speed[model.owner == k])
            if all(s is not None for s in stopped):
                break
            if newly:
                model.freeze(newly)
    draped = model.positions()
    speed = model.speeds()
    seconds = time.perf_counter() - start
    reports = []
    for k in range(len(scenes)):
        settled = stopped[k] is not None
        at, speeds = stopped[k] if settled else (frames, speed[model.owner == k])
        mine = speeds[model.free[model.owner == k]]
        if not len(mine):
            mine = np.zeros(1)
        reports.append({
            "engine": engine_version() + " SolverStyle3D",
            "device": device,
            "settled": bool(settled or float(np.mean(mine < settings.settle_speed)) >= settings.settle_fraction),
            "simulated_seconds": at / settings.fps,
            "settled_fraction": float(np.mean(mine < settings.settle_speed)),
            "speed_at_stop_m_s": {"median": float(np.median(mine)), "p95": float(np.percentile(mine, 95)),
                                  "max": float(mine.max())},
            "wall_seconds": seconds,
            "setup_seconds": setup,
            "seconds_per_simulated_second": (seconds - setup) / max(frames / settings.fps, 1e-9),
            "scenes_in_model": len(scenes),
            "relax": {"seconds": float(relax[0]), "damping_per_s": float(relax[1])},
            "body_motion_seconds": scenes[k].motion_frames / settings.fps,
            "pinned_vertices": int(sum(len(c.pinned) for c in scenes[k].cloths)),
            "seam_edges": int(model.seams[np.isin(model.model.edge_indices.numpy()[:, 2],
                                                  np.flatnonzero(model.owner == k))].sum()),
            "settings": settings.as_dict(),
        })
    return draped, reports


#: Frames :func:`at_rest` lets the cloth move from the shape it checks.
REST_FRAMES = 6


def at_rest(scene, settings, frames=REST_FRAMES):
    """:func:`at_rests` of one scene."""
    return at_rests([scene], settings, frames)[0]


def at_rests(scenes, settings, frames=REST_FRAMES):
    """How far the cloth of each of ``scenes`` is from rest: started at its given shape with no
    velocity, on its body, with its rest shape and pins, for ``frames`` frames (the scenes in one
    model, laid apart).

    Returns a dict per scene: ``rest_fraction`` (free vertices slower than the settle speed at the end),
    ``rest_speed_p95_m_s`` and ``rest_drift_max_m`` (the farthest a vertex moved). A settled drape
    stays where it is; a shape that is not one (a cut that never fell, a skinned garment on
    another pose) starts to fall or spring back (under gravity alone, 0.1 s falls at 1 m/s).
    """
    model = _Model(list(scenes), settings, os.environ.get("LGNPREP_DRAPE_DEVICE", "cpu"))
    for _ in range(frames):
        model.frame()
    speeds, results = model.speeds(), []
    for k, (scene, positions) in enumerate(zip(scenes, model.positions())):
        speed = speeds[model.free & (model.owner == k)]
        moved = np.concatenate(positions) - np.concatenate([c.vertices for c in scene.cloths])
        results.append({"rest_frames": int(frames),
                        "rest_fraction": float(np.mean(speed < settings.settle_speed)) if len(speed) else 1.0,
                        "rest_speed_p95_m_s": float(np.percentile(speed, 95)) if len(speed) else 0.0,
                        "rest_drift_max_m": float(np.linalg.norm(moved, axis=1).max())})
    return results
