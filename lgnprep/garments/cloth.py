"""Cloth garments: a cut drawn from the seed, its sewing pattern, draped by a cloth engine.

The chain, per garment (``lgnprep garments synth``):

1. **Cut.** The seeded cut parameters (:func:`lgnprep.garments.synth.sample_parameters`:
   category, sleeve or leg length, looseness, flare, hem, neckline, waist height) give a smooth
   shell around the making-pose body (no wrinkles: folds are the drape's to make), remeshed to
   even triangles of :attr:`ClothConfig.edge` (pymeshlab's isotropic remeshing).
2. **Pattern.** The shell is cut along its seams into panels and each panel is laid flat
   (:mod:`lgnprep.garments.pattern`): the flat panels are the cloth's rest state, stored as
   ``pattern.npy``.
3. **Drape.** newton's Style3D cloth drapes the sewn panels on the body under gravity, the waist
   of skirts and pants held (:mod:`lgnprep.garments.drape`; cached by content).
4. **Check.** Stretch against the pattern, penetration into the body, the speed at which the
   simulation stopped, self-intersections: a garment outside :data:`LIMITS` is rejected with the
   reason (the caller counts it and writes nothing).
"""

from dataclasses import dataclass

import igl
import numpy as np

from lgnprep.errors import LgnprepError
from lgnprep.garments.drape import DrapeSettings, drape
from lgnprep.garments.engine import Cloth, Scene, at_rest
from lgnprep.garments.pattern import flatten, panel_labels, stretch_summary
from lgnprep.garments.repair import boundary_loops
from lgnprep.geometry import mesh_topology, signed_distance
from lgnprep.geometry.triangles import self_intersecting_faces

#: What a draped garment must satisfy (docs/garments.md): stretch of its 3-D edges against the
#: pattern (the median, the 95th percentile, and the worst edge: no face twice its pattern's
#: size, which an outfit's layers must meet too); on the simulator's result, before any vertex
#: is set off the body, the depth of the deepest vertex inside the body (m) and the share of
#: vertices inside; the share set off; after the set-off, no vertex inside; the share of vertices
#: that had come to rest; and the share still at rest when the result is started again
#: (:func:`lgnprep.garments.engine.at_rest`).
LIMITS = {"stretch_median": (0.97, 1.04), "stretch_p95": 1.10, "stretch_max": 2.0,
          "penetration_before_set_off_m": 0.004, "inside_before_set_off": 0.01, "set_off_fraction": 0.05,
          "penetration_m": 0.0, "settled_fraction": 0.985, "rest_fraction": 0.95}
#: After the drape, cloth vertices closer to the body than this (the cloth's contact radius
#: lets a few dip in by a millimetre) are set this far out along the body's normal.
BODY_CLEARANCE = 0.002


@dataclass(frozen=True)
class ClothConfig:
    """How garments become cloth (``garments`` section: ``edge``, ``drape_seconds``)."""

    edge: float = 0.02  # m, target edge length of the cloth mesh
    drape: DrapeSettings = DrapeSettings()
    batch: int = 6  # garments draped together in one model (``garments.drape_batch``)
    patterns: str = "designed"  # every category from pattern programs, or "shell" (``garments.patterns``)

    @classmethod
    def of(cls, section):
        """The cloth of a :class:`~lgnprep.config.GarmentsConfig` section, or False when it asks
        for the offset shells (``drape: false``)."""
        if not section.drape:
            return False
        return cls(edge=section.edge, drape=DrapeSettings(max_seconds=section.drape_seconds),
                   batch=section.drape_batch, patterns=section.patterns)

    def designed(self, category):
        """Whether garments of ``category`` are drawn by a pattern program."""
        from lgnprep.garments.design import PROGRAMS

        return self.patterns == "designed" and category in PROGRAMS


#: After the remesh, vertices closer than this share of the edge are merged (then remeshed again).
SHORT_EDGE = 0.25


def remesh(vertices, faces, edge, merge=SHORT_EDGE):
    """Even triangles of about ``edge`` metres (pymeshlab isotropic remeshing, boundaries kept),
    without slivers: the isotropic remesh keeps the corners of the shell's openings, where the
    cut left edges of 0.1-1 mm (5-15 per top at 3 cm edges, angles down to 0.3 degrees; one such
    face of the demo's short-sleeved shirt stood at 12 times its pattern's size after the drape).
    So vertices closer than :data:`SHORT_EDGE` of the edge are merged and the mesh is remeshed
    twice more (tested: no edge below it, every angle above 10 degrees on the demo's cuts).
    ``merge``: that share instead (0: no merge). Every flag the filters take anywhere is passed:
    pymeshlab keeps a filter's parameters from its last call in the process, and after a
    ``collapseflag=False`` (:func:`lgnprep.garments.design.mesh_panel`'s second try) an imported
    shirt's fit remeshed into 8,892 faces instead of 2,220."""
    import pymeshlab

    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int32)))
    meshes.meshing_isotropic_explicit_remeshing(targetlen=pymeshlab.PureValue(edge), iterations=6, featuredeg=180,
                                                collapseflag=True)
    if merge > 0:
        meshes.meshing_merge_close_vertices(threshold=pymeshlab.PureValue(merge * edge))
        meshes.meshing_remove_null_faces()
        meshes.meshing_remove_duplicate_faces()
        meshes.meshing_remove_unreferenced_vertices()
    meshes.meshing_isotropic_explicit_remeshing(targetlen=pymeshlab.PureValue(edge), iterations=2, featuredeg=180,
                                                collapseflag=True)
    mesh = meshes.current_mesh()
    return np.asarray(mesh.vertex_matrix(), np.float64), np.asarray(mesh.face_matrix(), np.int64)


def waist_loop(vertices, faces):
    """Vertices of the highest boundary loop (a skirt's or a pant's waistband), ``(W,) int64``."""

    loops = [np.unique(half_edges) for half_edges, _ in boundary_loops(vertices, faces)]
    return max(loops, key=lambda loop: vertices[loop, 1].mean()).astype(np.int64)


def held_vertices(vertices, faces, category):
    """The vertices of a garment that a drape holds: a skirt's or pants' waist loop, else none."""
    if category in ("skirt", "pant"):
        return waist_loop(vertices, faces)
    return np.zeros(0, np.int64)


def clear_body(vertices, body, clearance=BODY_CLEARANCE):
    """``(vertices, moved)``: cloth vertices nearer the body than ``clearance`` set that far out
    along the body's normal at their closest point."""
    distance, _, closest, normals = igl.signed_distance(
        vertices, body.vertices, body.faces, igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
    near = np.flatnonzero(distance < clearance)
    vertices = vertices.copy()
    unit = normals[near] / np.maximum(np.linalg.norm(normals[near], axis=1, keepdims=True), 1e-12)
    vertices[near] = closest[near] + clearance * unit
    return vertices, len(near)


def stretch_problems(stretch, limits=LIMITS):
    """The stretch limits of ``limits`` that ``stretch`` (``median``, ``p95`` and, where the
    limits have ``stretch_max``, ``max``) misses, one text each."""
    low, high = limits["stretch_median"]
    problems = []
    if not low <= stretch["median"] <= high:
        problems.append(f"stretch median {stretch['median']:.3f} outside [{low}, {high}]")
    if stretch["p95"] > limits["stretch_p95"]:
        problems.append(f"stretch p95 {stretch['p95']:.3f} above {limits['stretch_p95']}")
    if "stretch_max" in limits and stretch["max"] > limits["stretch_max"]:
        problems.append(f"a face stretched {stretch['max']:.2f} times (limit {limits['stretch_max']})")
    return problems


def check_cloth(report, name):
    """Raise naming the limits a draped garment misses (:data:`LIMITS`)."""
    problems = stretch_problems(report["stretch"])
    if report["penetration_m"] > LIMITS["penetration_m"]:
        problems.append(f"{report['penetration_m'] * 100:.2f} cm inside the body")
    count = report["vertices"]
    if report["penetration_before_set_off_m"] > LIMITS["penetration_before_set_off_m"]:
        problems.append(f"{report['penetration_before_set_off_m'] * 1000:.1f} mm inside the body before the set-off "
                        f"(limit {LIMITS['penetration_before_set_off_m'] * 1000:.0f} mm)")
    if report["inside_before_set_off"] > LIMITS["inside_before_set_off"] * count:
        problems.append(f"{report['inside_before_set_off']} of {count} vertices inside the body before the set-off "
                        f"(limit {LIMITS['inside_before_set_off']:.0%})")
    if report["vertices_set_off_the_body"] > LIMITS["set_off_fraction"] * count:
        problems.append(f"{report['vertices_set_off_the_body']} of {count} vertices set off the body "
                        f"(limit {LIMITS['set_off_fraction']:.0%})")
    rest = report.get("rest_check")
    if rest is not None and rest["rest_fraction"] < LIMITS["rest_fraction"]:
        problems.append(f"not at rest: started again from the drape, {rest['rest_fraction'] * 100:.1f}% of the "
                        f"vertices stayed slower than {report['drape']['settings']['settle_speed'] * 100:.0f} cm/s")
    if report["drape"]["settled_fraction"] < LIMITS["settled_fraction"]:
        problems.append(f"not settled: {report['drape']['settled_fraction'] * 100:.1f}% of the vertices slower "
                        f"than {report['drape']['settings']['settle_speed'] * 100:.0f} cm/s after "
                        f"{report['drape']['simulated_seconds']:.1f} s")
    if report["self_intersecting_faces"]:
        problems.append(f"{report['self_intersecting_faces']} self-intersecting faces")
    if problems:
        raise LgnprepError(f"{name}: rejected after draping: " + "; ".join(problems))


@dataclass(frozen=True)
class Cut:
    """A garment cut into panels and sewn around the body, before its drape."""

    vertices: np.ndarray  # (V, 3): the remeshed shell, the drape's start
    faces: np.ndarray  # (F, 3)
    pattern: np.ndarray  # (F, 3, 2): the flat panels, its rest shape
    panels: np.ndarray  # (F,) panel of each face
    pinned: np.ndarray  # (P,) the waist of a skirt or pant, held
    sewing: dict = None  # a designed pattern's readable file (lgnprep.garments.design.Pattern.as_dict)
    drape_seconds: float = 0.0  # simulated seconds its drape may need at least (a circle skirt's flutes settle late)

    def drape_item(self, body):
        """The arguments of :func:`~lgnprep.garments.drape.drape` (and of ``drape_batch``)."""
        return (self.vertices, self.faces, self.pattern, self.pinned, body.vertices, body.faces)

    def scene(self, draped, body):
        return Scene((Cloth(draped, self.faces, self.pattern, self.pinned),), body.vertices, body.faces)


def cut_cloth(shell_vertices, shell_faces, category, body, marks, config=ClothConfig(), name="garment", sleeved=True):
    """Remesh the shell to the cloth's edge, cut it into panels and lay them flat: a :class:`Cut`.
    Raises naming the problem when the remeshed shell changed its openings."""
    vertices, faces = remesh(shell_vertices, shell_faces, config.edge)
    before = mesh_topology(shell_faces, len(shell_vertices))
    after = mesh_topology(faces, len(vertices))
    if (after.boundary_loops, after.components, after.non_manifold_edges) != (before.boundary_loops, 1, 0):
        raise LgnprepError(f"{name}: remeshing changed the cloth ({after.boundary_loops} loops, {after.components} "
                           f"components, {after.non_manifold_edges} non-manifold edges)")
    panels = panel_labels(vertices, faces, category, marks, sleeved)
    pattern = flatten(vertices, faces, panels, name)
    return Cut(vertices, faces, pattern, panels, held_vertices(vertices, faces, category))


def finish_cloth(cut, draped, drape_report, rest, body, config=ClothConfig(), name="garment"):
    """Measure the drape of ``cut`` (``rest``: its :func:`~lgnprep.garments.engine.at_rest`),
    set it off the body and check it against :data:`LIMITS`: ``(vertices, faces, pattern,
    panels, report)``, or an error naming the limits it misses."""
    raw_depth = signed_distance(body.vertices, body.faces, draped)  # the simulator's result, before any set-off
    draped, nudged = clear_body(draped, body)
    depth = signed_distance(body.vertices, body.faces, draped)
    faces, pattern = cut.faces, cut.pattern
    report = {
        "vertices": int(len(draped)),
        "penetration_before_set_off_m": float(max(0.0, -raw_depth.min())),
        "inside_before_set_off": int((raw_depth < 0).sum()),
        "rest_check": rest,
        "panels": int(cut.panels.max() + 1),
        "pattern": "pattern.npy",
        "edge_m": float(config.edge),
        "stretch": stretch_summary(draped, faces, pattern),
        "stretch_before_drape": stretch_summary(cut.vertices, faces, pattern),
        "penetration_m": float(max(0.0, -depth.min())),
        "vertices_set_off_the_body": int(nudged),
        "self_intersecting_faces": int(self_intersecting_faces(draped, faces)),
        "drape": drape_report,
    }
    check_cloth(report, name)
    return draped, faces, pattern, cut.panels, report


def make_cloth(shell_vertices, shell_faces, category, body, marks, config=ClothConfig(), name="garment",
               log=None, sleeved=True):
    """The cloth garment of one shell: ``(vertices, faces, pattern (F, 3, 2), panels (F,), report)``:
    :func:`cut_cloth`, draped alone, :func:`finish_cloth`.

    Raises :class:`~lgnprep.errors.LgnprepError` naming the problem when the remeshed shell
    changed its openings or the draped garment misses :data:`LIMITS`.
    """
    cut = cut_cloth(shell_vertices, shell_faces, category, body, marks, config, name, sleeved)
    draped, drape_report = drape(*cut.drape_item(body), config.drape, log)
    rest = at_rest(cut.scene(draped, body), config.drape)
    return finish_cloth(cut, draped, drape_report, rest, body, config, name)
