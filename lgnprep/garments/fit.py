"""Fitting an imported garment to the body with the cloth simulator (``garments import``;
``--no-fit`` keeps the rigid placement alone).

A garment made on another body keeps its file's shape when it is only placed
(:mod:`lgnprep.garments.place`): folds that rested on that body, cloth that lies inside anny
where the other body was slimmer. The fit drapes it on anny in the making pose with the same
engine, settings and checks as a synthesized garment (:mod:`lgnprep.garments.drape`,
:data:`lgnprep.garments.cloth.LIMITS`):

1. **Measured first.** How deep the placed garment lies inside the body, and how much of it,
   before anything moves it (``before``).
2. **Let out.** Where more than :data:`LET_OUT_INSIDE` of it lies inside the body (made for a
   slimmer or smaller person), it is let out: grown uniformly about the middle of its top (a
   top's collar, a bottom's waist) or about its centroid, whichever needs less, by the least scale, found by bisection up to
   :data:`MAX_LET_OUT`, that leaves no more than that share inside (``rest_scale``), and its
   rest shape with it. The few vertices still inside are then moved out along the body's
   normal to :data:`LET_OUT_M` from the skin: the drape takes them from there. Shrinking a
   garment that is too small only makes it worse; it has to be let out.
3. **Its own shape at rest.** The rest shape is the garment's own 3-D shape: each face laid flat
   by itself in its plane, the grain vertical (:func:`own_shape_pattern`), times ``rest_scale``;
   written as the garment's ``pattern.npy``, face for face, so that the outfits' stretch checks
   apply to it as to a synthesized garment. No edge is a seam
   (:func:`~lgnprep.garments.engine.laid_face_by_face`): every edge bends as cloth does.
4. **Draped and checked.** Gravity, the body and its own contacts; a skirt's or pant's waist held
   where it was placed. The result is checked as a synthesized garment's drape is (stretch
   against the rest shape, penetration on the simulator's result before any set-off, settling,
   at rest when started again, self-intersections) and refused naming what it misses. The
   stretch against the file's own edge lengths (times the placement's scale) is reported beside
   it (``stretch_against_file``).
"""

import numpy as np

from lgnprep.errors import LgnprepError
from lgnprep.garments.cloth import BODY_CLEARANCE, check_cloth, clear_body, held_vertices
from lgnprep.garments.drape import DrapeSettings, drape
from lgnprep.garments.engine import Cloth, Scene, at_rest
from lgnprep.garments.pattern import stretch_summary
from lgnprep.geometry import signed_distance
from lgnprep.geometry.triangles import self_intersecting_faces

#: Where the let-out puts a vertex that lay inside the body: this far out along the body's
#: normal (m): the cloth's contact radius and a millimetre.
LET_OUT_M = DrapeSettings().particle_radius + 0.001
#: The share of the vertices inside the body above which the garment is grown, and the largest
#: growth (a garment that needs more was made for another kind of body: refused).
LET_OUT_INSIDE, MAX_LET_OUT = 0.01, 1.4


def own_shape_pattern(vertices, faces, up=(0.0, 1.0, 0.0)):
    """``(F, 3, 2)``: each face of the 3-D mesh laid flat by itself, its corners projected on two
    axes of its own plane: ``y`` along ``up`` as the face sees it (the grain), ``x`` across, so
    that each triangle keeps its edge lengths and its winding (a positive area). A face that
    ``up`` meets nearly square on takes +Z as its grain instead."""
    corners = np.asarray(vertices, np.float64)[np.asarray(faces, np.int64)]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    grain = np.broadcast_to(np.asarray(up, np.float64), normal.shape).copy()
    grain -= np.einsum("fk,fk->f", grain, normal)[:, None] * normal
    steep = np.linalg.norm(grain, axis=1) < 0.1
    if steep.any():
        front = np.array([0.0, 0.0, 1.0])
        grain[steep] = front - (normal[steep] @ front)[:, None] * normal[steep]
    grain /= np.maximum(np.linalg.norm(grain, axis=1, keepdims=True), 1e-300)
    across = np.cross(grain, normal)  # across x grain = normal: the flat triangle winds as the face does
    return np.stack([np.einsum("fck,fk->fc", corners, across), np.einsum("fck,fk->fc", corners, grain)], axis=-1)


def let_out(vertices, faces, body, name="garment"):
    """``(vertices, rest_scale, moved)`` (module docstring, step 2): the garment grown by
    ``rest_scale`` (1 when no more than :data:`LET_OUT_INSIDE` of it is inside), then the
    vertices still inside moved out to :data:`LET_OUT_M` along the body's normal (``moved`` of them)."""
    middle = vertices.mean(axis=0)
    centres = (np.array([middle[0], vertices[:, 1].max(), middle[2]]), middle)  # the top's middle, the centroid

    def grown(scale, centre):
        return centre + scale * (vertices - centre)

    def inside(scale, centre):
        return float(np.mean(signed_distance(body.vertices, body.faces, grown(scale, centre)) < 0))

    scale, centre = 1.0, centres[0]
    if inside(1.0, centre) > LET_OUT_INSIDE:
        found = []
        for centre in centres:
            if inside(MAX_LET_OUT, centre) > LET_OUT_INSIDE:
                continue
            low, high = 1.0, MAX_LET_OUT
            for _ in range(12):  # to 0.01%
                half = 0.5 * (low + high)
                low, high = (half, high) if inside(half, centre) > LET_OUT_INSIDE else (low, half)
            found.append((high, centre))
        if not found:
            raise LgnprepError(f"{name}: {inside(1.0, centres[0]) * 100:.0f}% of it lies inside the body, and grown by "
                               f"{MAX_LET_OUT} (the most the fit lets a garment out) still "
                               f"{min(inside(MAX_LET_OUT, c) for c in centres) * 100:.0f}%: not a garment for this body, "
                               "or placed wrongly (pass --offset, or --no-fit to keep it)")
        scale, centre = min(found, key=lambda item: item[0])
    out = grown(scale, centre)
    still = signed_distance(body.vertices, body.faces, out) < 0.0
    moved = 0
    if still.any():
        out[still], moved = clear_body(out[still], body, LET_OUT_M)
    return out, float(scale), moved


def fit_by_cloth(vertices, faces, category, body, settings=DrapeSettings(), name="garment", log=None):
    """The placed garment draped on ``body`` (module docstring): ``(vertices, pattern (F, 3, 2),
    report)``, or an :class:`~lgnprep.errors.LgnprepError` naming the limits the drape misses."""
    vertices = np.asarray(vertices, np.float64)
    faces = np.asarray(faces, np.int64)
    depth = signed_distance(body.vertices, body.faces, vertices)
    before = {"inside_fraction": float(np.mean(depth < 0)), "penetration_m": float(max(0.0, -depth.min())),
              "median_gap_m": float(np.median(depth))}
    start, rest_scale, moved = let_out(vertices, faces, body, name)
    pattern = own_shape_pattern(vertices, faces) * rest_scale
    pinned = held_vertices(start, faces, category)
    draped, drape_report = drape(start, faces, pattern, pinned, body.vertices, body.faces, settings, log)
    rest = at_rest(Scene((Cloth(draped, faces, pattern, pinned),), body.vertices, body.faces), settings)
    raw = signed_distance(body.vertices, body.faces, draped)  # the simulator's result, before any set-off
    set_off, nudged = clear_body(draped, body)
    after = signed_distance(body.vertices, body.faces, set_off)
    report = {
        "vertices": int(len(draped)),
        "before": before,
        "let_out_vertices": moved,
        "rest_scale": rest_scale,
        "pattern": "pattern.npy",
        "stretch": stretch_summary(set_off, faces, pattern),
        "stretch_before_drape": stretch_summary(start, faces, pattern),
        "stretch_against_file": stretch_summary(set_off, faces, pattern / rest_scale),
        "penetration_before_set_off_m": float(max(0.0, -raw.min())),
        "inside_before_set_off": int((raw < 0).sum()),
        "penetration_m": float(max(0.0, -after.min())),
        "vertices_set_off_the_body": int(nudged),
        "body_clearance_m": BODY_CLEARANCE,
        "self_intersecting_faces": int(self_intersecting_faces(set_off, faces)),
        "rest_check": rest,
        "drape": drape_report,
    }
    try:
        check_cloth(report, f"{name}: the fit on the body")
    except LgnprepError as error:
        raise LgnprepError(f"{error} (--no-fit imports it as placed)") from None
    return set_off, pattern, report
