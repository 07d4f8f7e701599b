"""Fitting an imported garment to the body with the cloth simulator (``garments import``;
``--no-fit`` keeps the rigid placement alone).

A garment made on another body keeps its file's shape when it is only placed
(:mod:`lgnprep.garments.place`): folds that rested on that body, cloth that lies inside anny
where the other body was slimmer. The fit drapes it on anny in the making pose with the same
engine, settings and checks as a synthesized garment (:mod:`lgnprep.garments.drape`,
:data:`lgnprep.garments.cloth.LIMITS`):

1. **Cloth triangles.** A file whose triangles a simulator would choke on (slivers, or finer
   than the library's: :data:`SLIVER_DEG`, :data:`DENSE`) is remeshed into the library's even triangles
   (:func:`~lgnprep.garments.cloth.remesh`, boundaries kept) of :data:`FIT_EDGE`, or of the
   file's own where that is coarser (``remesh``). A file's triangles are made for
   its picture, not for a simulator: DiffAvatar's poncho has 61 faces with an angle under 10°
   (down to 0.2°, edges of 1 mm), and draped as it came it tangled (a face 9 times its rest
   size, not settled after 3 s); remeshed, it settles in 0.75 s. Its dress (39,435 faces at
   6 mm) drapes at a fifth of the cost. Close vertices are merged as for the library's cloth,
   or less where that would close an opening (:data:`MERGES`); a remesh that changes the
   count of openings at every share is refused.
2. **Measured first.** How deep the placed garment lies inside the body, and how much of it,
   before anything moves it (``before``).
3. **Let out.** Where more than :data:`LET_OUT_INSIDE` of it lies inside the body (made for a
   slimmer or smaller person), it is let out: grown uniformly about the middle of its top (a
   top's collar, a bottom's waist) or about its centroid, whichever needs less, by the least scale, found by bisection up to
   :data:`MAX_LET_OUT`, that leaves no more than that share inside (``rest_scale``), and its
   rest shape with it. The few vertices still inside are then moved out along the body's
   normal to :data:`LET_OUT_M` from the skin: the drape takes them from there. Shrinking a
   garment that is too small only makes it worse; it has to be let out.
4. **Its own shape at rest.** The rest shape is the garment's own 3-D shape: each face laid flat
   by itself in its plane, the grain vertical (:func:`own_shape_pattern`), times ``rest_scale``;
   written as the garment's ``pattern.npy``, face for face, so that the outfits' stretch checks
   apply to it as to a synthesized garment. No edge is a seam
   (:func:`~lgnprep.garments.engine.laid_face_by_face`): every edge bends as cloth does.
5. **Draped and checked.** Gravity, the body and its own contacts; a skirt's or pant's waist held
   where it was placed. The result is checked as a synthesized garment's drape is (stretch
   against the rest shape, penetration on the simulator's result before any set-off, settling,
   at rest when started again, self-intersections) and refused naming what it misses. The
   stretch against the file's own edge lengths (times the placement's scale) is reported beside
   it (``stretch_against_file``).
"""

import numpy as np

from lgnprep.errors import LgnprepError
from lgnprep.garments.cloth import (BODY_CLEARANCE, SHORT_EDGE, ClothConfig, check_cloth, clear_body, held_vertices,
                                   remesh)
from lgnprep.garments.drape import DrapeSettings, drape
from lgnprep.garments.engine import Cloth, Scene, at_rest
from lgnprep.garments.pattern import stretch_summary
from lgnprep.garments.repair import face_areas
from lgnprep.geometry import mesh_topology, signed_distance
from lgnprep.geometry.triangles import self_intersecting_faces

#: Where the let-out puts a vertex that lay inside the body: this far out along the body's
#: normal (m): the cloth's contact radius and a millimetre.
LET_OUT_M = DrapeSettings().particle_radius + 0.001
#: The share of the vertices inside the body above which the garment is grown, and the largest
#: growth (a garment that needs more was made for another kind of body: refused).
LET_OUT_INSIDE, MAX_LET_OUT = 0.01, 1.4
#: The edge the fit remeshes a garment to (m): the library's cloth (:class:`~lgnprep.garments.cloth.ClothConfig`).
FIT_EDGE = ClothConfig().edge
#: A file is remeshed when a face of it has an angle under this (degrees; a simulator's sliver),
#: or when its triangles are finer than this share of :data:`FIT_EDGE` (the cost of the drape
#: grows with the faces); otherwise its own triangles are draped. DiffAvatar's poncho (0.2 deg)
#: and dress (1.7 deg, 0.6 cm) are remeshed, its T-shirt (26 deg) and polo (7 deg, 1.7 cm) are
#: not: remeshed, the polo's collar, repaired with handles beside it, tangled (a face 3.3x).
SLIVER_DEG, DENSE = 5.0, 0.6
#: The remesh merges vertices closer than these shares of the edge, the first that keeps the
#: garment's openings and leaves no non-manifold edge: the library's cuts take the first; a
#: slit of 4 mm (tested) and DiffAvatar's polo (its collar repaired, a handle beside it) lose an
#: opening to it and keep it with a tenth.
MERGES = (SHORT_EDGE, 0.1, 0.0)


def smallest_angles(vertices, faces):
    """``(F,)`` each triangle's smallest angle, degrees."""
    corners = np.asarray(vertices, np.float64)[np.asarray(faces, np.int64)]
    sides = np.roll(corners, -1, axis=1) - corners  # side k runs from corner k to corner k+1
    length = np.maximum(np.linalg.norm(sides, axis=2), 1e-300)
    cosine = -np.einsum("fkd,fkd->fk", sides, np.roll(sides, 1, axis=1)) / (length * np.roll(length, 1, axis=1))
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))).min(axis=1)


def cloth_mesh(vertices, faces, name="garment", edge=FIT_EDGE):
    """``(vertices, faces, report)`` (module docstring, step 1): the garment as it is, unless a
    face of it is a sliver or its triangles are finer than the cloth's (:data:`SLIVER_DEG`,
    :data:`DENSE`); then remeshed into even triangles of ``edge``, or of its own density where that is coarser (the edge of an
    equilateral triangle of its mean face area: slivers' long sides do not count); refused by ``name`` when
    the remesh changes its count of openings or leaves it non-manifold at every share of
    :data:`MERGES`."""
    area = face_areas(vertices, faces)
    own = float(np.sqrt(4.0 / np.sqrt(3.0) * area.mean()))  # the file's density: the equilateral edge of its mean face
    target = max(float(edge), own)
    smallest = float(smallest_angles(vertices, faces).min())
    report = {"edge_in_file_m": own, "smallest_angle_in_file_deg": smallest, "faces_in_file": int(len(faces)),
              "area_in_file_m2": float(area.sum())}
    why = [reason for reason, yes in ((f"an angle of {smallest:.1f} deg", smallest < SLIVER_DEG),
                                      (f"triangles of {own * 100:.1f} cm", own < DENSE * edge)) if yes]
    if not why:
        return vertices, faces, {**report, "remeshed": False, "faces": int(len(faces)), "area_m2": float(area.sum())}
    before = mesh_topology(faces, len(vertices))
    for merge in MERGES:
        out, out_faces = remesh(vertices, faces, target, merge)
        after = mesh_topology(out_faces, len(out))
        if after.boundary_loops == before.boundary_loops and not after.non_manifold_edges:
            break
    else:
        raise LgnprepError(f"{name}: remeshed for the cloth simulator at {target * 100:.1f} cm, it has "
                           f"{after.boundary_loops} openings (the file {before.boundary_loops}) and "
                           f"{after.non_manifold_edges} non-manifold edges: openings narrower than the cloth's "
                           "triangles? (--no-fit imports it as placed)")
    out_area = face_areas(out, out_faces).sum()
    report.update(remeshed=True, why=", ".join(why), edge_m=target, merge=merge, faces=int(len(out_faces)),
                  area_m2=float(out_area),
                  smallest_angle_deg=float(smallest_angles(out, out_faces).min()))
    return out, out_faces, report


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
    """``(vertices, rest_scale, moved)`` (module docstring, step 3): the garment grown by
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
    """The placed garment remeshed and draped on ``body`` (module docstring): ``(vertices, faces,
    pattern (F, 3, 2), report)``, or an :class:`~lgnprep.errors.LgnprepError` naming the limits
    the drape misses."""
    vertices = np.asarray(vertices, np.float64)
    depth = signed_distance(body.vertices, body.faces, vertices)  # the placed file, before anything moves it
    before = {"inside_fraction": float(np.mean(depth < 0)), "penetration_m": float(max(0.0, -depth.min())),
              "median_gap_m": float(np.median(depth))}
    vertices, faces, remeshed = cloth_mesh(vertices, np.asarray(faces, np.int64), name)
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
        "remesh": remeshed,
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
    return set_off, faces, pattern, report
