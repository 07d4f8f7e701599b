"""Outfits draped as outfits: every garment of an outfit simulated on that outfit's body, in
its pose, each resting on the ones it covers (``combine.posing: drape``; see ``docs/outfits.md``).

The outfit is first draped in the making pose (the T-pose of the library's drapes), inside out
(:func:`lgnprep.outfits.combine._drape_outfit`), from each library drape carried to the
outfit's phenotype and pushed outside the layers it covers by the geometric correction
(:mod:`lgnprep.outfits.correct`; cloth contact keeps layers apart, it cannot undo a start that
is already tangled). Then the body moves into each of the outfit's poses and carries the whole
outfit there, its layers on one another (:func:`lgnprep.outfits.combine._drape_into_pose`; a scene
with a ``motion``; in stages when that does not pass its checks). The rest
shape of each garment is its pattern, *graded* for the outfit's body (:func:`grade_pattern`),
not its start: the cloth hangs from the body and from the layers under it as cloth does. Skirts
and pants are held at their waist. Then every layer is checked with the library's cloth limits
(:func:`check_layers`), penetration into the body counted on the simulator's result before any
vertex is set off it, and whether the result is at rest is measured by starting it again
(:func:`lgnprep.garments.engine.at_rest`).
"""

import numpy as np

from lgnprep.garments.cloth import BODY_CLEARANCE, LIMITS, clear_body, held_vertices, stretch_problems
from lgnprep.garments.engine import Cloth, Scene, at_rest, pattern_panels, simulate_scenes
from lgnprep.garments.pattern import stretch_summary
from lgnprep.geometry import signed_distance
from lgnprep.geometry.triangles import self_intersecting_faces

#: What every layer of a draped outfit must satisfy: the library's limits
#: (:data:`lgnprep.garments.cloth.LIMITS`: stretch, no face stretched more than twice its
#: pattern's size, the body contact measured before any vertex is set off the body, the rest
#: check). Skinning a T-pose drape to the rest pose stretched faces 40-fold at the armpits.
#: And a layer stays on the body: its median vertex within ``off_body_median_m`` of it (a
#: sleeveless coat of the [shirt, pant, coat] rules fell 5 m in the joint drape; only the settle
#: check had seen it, as "58.3% settled").
#: The outfit's limits: the library's, the cloth's median distance from the body, and how far the
#: farthest vertex may move when the result is started again at rest (``rest_drift_m``, in the
#: check's 0.1 s) for a result that misses the rest fraction to be at rest all the same. Started
#: again, a settled skirt over a tucked shirt kept 8-10% of its vertices at 2-3 cm/s (the contacts'
#: springs taking up the weight again) while none moved more than 1 mm, and a sheet lying on a slab
#: moves 2 mm taking up its contact; a start that is not a drape (skinned to another pose, the
#: sewn panels, a sheet 5 cm up) falls or springs back by centimetres.
OUTFIT_LIMITS = dict(LIMITS, off_body_median_m=0.25, rest_drift_m=0.003)


def _metrics(points, pattern):
    """Per face, the metric ``F^T F`` ``(F, 2, 2)`` of the map from its flat triangle to
    ``points (F, 3, 3)``, and the flat area ``(F,)``."""
    flat = np.stack([pattern[:, 1] - pattern[:, 0], pattern[:, 2] - pattern[:, 0]], axis=2)  # (F, 2, 2)
    solid = np.stack([points[:, 1] - points[:, 0], points[:, 2] - points[:, 0]], axis=2)  # (F, 3, 2)
    area = 0.5 * np.abs(np.linalg.det(flat))
    gradient = solid @ np.linalg.inv(flat)  # (F, 3, 2)
    return np.einsum("fki,fkj->fij", gradient, gradient), area


def _root(matrix):
    """The symmetric square root of a symmetric positive definite ``(2, 2)`` matrix."""
    values, vectors = np.linalg.eigh(matrix)
    return (vectors * np.sqrt(np.maximum(values, 1e-12))) @ vectors.T


def grade_pattern(pattern, faces, made_on, moved_to):
    """The pattern graded for another body: ``(F, 3, 2) float64``.

    ``made_on (V, 3)`` is the garment as draped on the body it was made for (at rest on its
    pattern), ``moved_to (V, 3)`` the same garment carried to the other body in the same pose
    (each vertex following the body's shape change under it). Each panel is scaled in its own
    plane by one symmetric 2x2 map ``G`` about its centre, chosen so that the carried garment
    stands to the graded panel as the draped one stood to the original: with ``M`` the panel's
    area-weighted metrics of the two shapes against the panel,
    ``G = M_made^(-1/2) M_moved^(1/2)`` (symmetrised). A wider body widens each panel across
    its grain, a taller one lengthens it along it, as proportional grading does; folds and
    sag are not in ``G`` (one linear map per panel), so they are the simulation's to make
    again.
    """
    faces = np.asarray(faces, np.int64)
    panels = pattern_panels(pattern)
    made, area = _metrics(np.asarray(made_on, np.float64)[faces], pattern)
    moved, _ = _metrics(np.asarray(moved_to, np.float64)[faces], pattern)
    graded = np.array(pattern, dtype=np.float64)
    for panel in range(panels.max() + 1):
        chosen = panels == panel
        weight = area[chosen][:, None, None] / area[chosen].sum()
        grade = np.linalg.inv(_root((made[chosen] * weight).sum(axis=0))) @ _root((moved[chosen] * weight).sum(axis=0))
        grade = 0.5 * (grade + grade.T)
        centre = pattern[chosen].reshape(-1, 2).mean(axis=0)
        graded[chosen] = (pattern[chosen] - centre) @ grade.T + centre
    return graded


def outfit_scene(layers, patterns, body, fixed=(), motion=None):
    """The :class:`~lgnprep.garments.engine.Scene` of an outfit: ``layers`` ``[(vertices, faces,
    category), ...]`` of its garments (inside out, from their start), ``patterns`` their rest
    shapes, on ``body`` (vertices, faces). Skirts and pants are held at their waist; the layers
    numbered in ``fixed`` (0-based, in ``layers``) are held whole (cloth that others rest on).
    ``motion``: the body's vertices per frame as it moves into ``body`` (the layers start on its
    first frame; held vertices follow the body), or None for a body that stays."""
    cloths = []
    for k, ((vertices, faces, category), pattern) in enumerate(zip(layers, patterns)):
        pinned = np.arange(len(vertices), dtype=np.int64) if k in fixed else held_vertices(vertices, faces, category)
        cloths.append(Cloth(np.asarray(vertices, np.float64), np.asarray(faces, np.int64),
                            np.asarray(pattern, np.float64), pinned))
    return Scene(tuple(cloths), np.asarray(body[0], np.float64), np.asarray(body[1], np.int64),
                 None if motion is None else np.asarray(motion, np.float64))


class _BodyProxy:
    def __init__(self, vertices, faces):
        self.vertices, self.faces = vertices, faces


def check_layers(scene, draped, settings, names, limits=OUTFIT_LIMITS):
    """Measure every draped layer of ``scene`` (before any set-off) and set it off the body.

    Returns ``(vertices per layer, reports per layer, problems)``: the vertices after
    :func:`~lgnprep.garments.cloth.clear_body`, a report per layer (``stretch``,
    ``penetration_before_set_off_m``, ``inside_before_set_off``, ``vertices_set_off_the_body``,
    ``self_intersecting_faces``, and the outfit's rest check on the first layer's report), and
    the list of limits missed, each naming its layer.
    """
    body = _BodyProxy(scene.body_vertices, scene.body_faces)
    problems, reports, result = [], [], []
    for cloth, vertices, name in zip(scene.cloths, draped, names):
        depth = signed_distance(body.vertices, body.faces, vertices)
        inside = depth < 0
        cleared, nudged = clear_body(vertices, body)
        report = {
            "stretch": stretch_summary(cleared, cloth.faces, cloth.pattern),
            "median_distance_from_body_m": float(np.median(depth)),
            "penetration_before_set_off_m": float(max(0.0, -depth.min())),
            "inside_before_set_off": int(inside.sum()),
            "vertices_set_off_the_body": int(nudged),
            "self_intersecting_faces": int(self_intersecting_faces(cleared, cloth.faces)),
            "set_off_m": BODY_CLEARANCE,
        }
        count = len(vertices)
        problems.extend(f"{name}: {problem}" for problem in stretch_problems(report["stretch"], limits))
        if report["penetration_before_set_off_m"] > limits["penetration_before_set_off_m"]:
            problems.append(f"{name}: {report['penetration_before_set_off_m'] * 1000:.1f} mm inside the body "
                            f"(limit {limits['penetration_before_set_off_m'] * 1000:.0f} mm)")
        if inside.sum() > limits["inside_before_set_off"] * count:
            problems.append(f"{name}: {inside.sum()} of {count} vertices inside the body "
                            f"(limit {limits['inside_before_set_off']:.0%})")
        if nudged > limits["set_off_fraction"] * count:
            problems.append(f"{name}: {nudged} of {count} vertices set off the body "
                            f"(limit {limits['set_off_fraction']:.0%})")
        if report["self_intersecting_faces"]:
            problems.append(f"{name}: {report['self_intersecting_faces']} self-intersecting faces")
        off = report["median_distance_from_body_m"]
        if off > limits.get("off_body_median_m", np.inf):
            problems.append(f"{name}: off the body, its median vertex {off:.2f} m from it (limit "
                            f"{limits['off_body_median_m']:.2f} m: the cloth fell or was thrown off)")
        reports.append(report)
        result.append(cleared)
    resting = at_rest(Scene(tuple(Cloth(v, c.faces, c.pattern, c.pinned) for v, c in zip(draped, scene.cloths)),
                            scene.body_vertices, scene.body_faces), settings)
    reports[0]["rest_check"] = resting
    if resting["rest_fraction"] < limits["rest_fraction"] and resting["rest_drift_max_m"] > limits.get("rest_drift_m", 0.0):
        problems.append(f"not at rest: started again from the result, {resting['rest_fraction']:.1%} of the "
                        f"vertices stayed slower than {settings.settle_speed * 100:.0f} cm/s "
                        f"(limit {limits['rest_fraction']:.0%}; moved up to "
                        f"{resting['rest_drift_max_m'] * 100:.1f} cm, limit {limits.get('rest_drift_m', 0.0) * 100:.1f} cm)")
    return result, reports, problems


#: The start of a layered drape is the pose's skinned cloth: for its first 0.3 s its velocities
#: decay at 30/s (:func:`lgnprep.garments.engine.simulate_scenes`' ``relax``). At the air's 2/s a
#: skirt skinned to the walk pose sprang back through a leg (3 vertices 37 mm inside it).
RELAX = (0.3, 30.0)


def drape_layers(scene, settings, log=None, relax=RELAX):
    """Simulate the cloth of ``scene`` (the held layers stay): ``(vertices per layer, report)``."""
    (draped,), (report,) = simulate_scenes([scene], settings, log, relax)
    return draped, report
