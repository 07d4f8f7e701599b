"""``lgnprep combine``: layered outfits on the posed body, corrected and verified.

Plan (main process, :mod:`lgnprep.outfits.plan`): draw valid combinations from the library
with the rules. Work (one job per outfit, serial or in a process pool): pose the outfit
(:mod:`lgnprep.outfits.posing`), correct intersections inside out
(:mod:`lgnprep.outfits.correct`), measure every covering pair before and after, and write the
outfit folder, or a rejection record with its reason; then the summary
(:mod:`lgnprep.outfits.summary`). See ``docs/outfits.md``.
"""

import dataclasses
import functools
import json
import threading
import time
from pathlib import Path

import numpy as np
import yaml

from lgnprep import __version__, conventions
from lgnprep.appearance.fabric import face_colours
from lgnprep.body.anny_body import ensure_model_cache, load_body_model
from lgnprep.categories import preview_rgb
from lgnprep.config import CombineConfig
from lgnprep.errors import LgnprepError
from lgnprep.garments import warm
from lgnprep.garments.cloth import BODY_CLEARANCE, held_vertices, stretch_problems
from lgnprep.garments.drape import DrapeSettings
from lgnprep.geometry.contact import PENETRATION_TOLERANCE, Surface, first_hit_distances, penetration, shared_work
from lgnprep.geometry.untangle import untangle
from lgnprep.geometry.winding import inside_out
from lgnprep.io.atomic import atomic_folder, check_replaceable, write_text
from lgnprep.io.safety import remove_stale_temps
from lgnprep.names import COMBINE_RECORD, COMBINE_SECONDS, COMBINE_SUMMARY, REJECTED_DIR, resolved_config
from lgnprep.outfits.correct import correct_layer
from lgnprep.outfits.folder import HAIR, META, Layer, mesh_name, pattern_name, uv_name, write_outfit
from lgnprep.outfits.layered import OUTFIT_LIMITS, check_layers, drape_layers, outfit_scene
from lgnprep.outfits.plan import parse_body_params, plan_specs
from lgnprep.garments.engine import simulate_scenes
from lgnprep.garments.pattern import stretch_summary
from lgnprep.garments.synth import MAKING_POSE
from lgnprep.outfits.posing import Posing, body_motion, making_spec, pose_job
from lgnprep.outfits.summary import format_table, summarise
from lgnprep.run.executors import as_finished, make_executor
from lgnprep.run.progress import Progress
from lgnprep.run.stage import stage_seed

#: Default clearance between a layer and each layer it covers, metres.
CLEARANCE = CombineConfig.clearance
REJECTED = REJECTED_DIR
#: The resolved config, written beside the outfits.
CONFIG_FILE = resolved_config("combine")


def plan(library, poses, count, seed, body_params="default", rules_path=None, log=print):
    """Every outfit job, posed (:func:`~lgnprep.outfits.plan.plan_specs` then
    :func:`~lgnprep.outfits.posing.pose_job` in this process)."""
    posing = Posing()
    return [pose_job(spec, posing) for spec in plan_specs(library, poses, count, seed, body_params, rules_path,
                                                          log=log)]


# ------------------------------------------------------------------------------------- work

def _orientation_problem(layer, body):
    """A garment whose winding number is -1 around the body is oriented inwards."""
    if inside_out(layer["vertices"], layer["faces"], body["vertices"]):
        return (f"{layer['library_path']}: faces are oriented inwards (winding number about -1 "
                f"around the body); flip the garment's faces")
    return None


#: Correction and untangling alternate at most this many times per layer.
CLEAN_ROUNDS = 4


def _unsettled(report, settings, where=""):
    """The problem of a drape ``report`` that did not settle: ``not settled in the pose, 97.2%
    of the vertices slower than 2 cm/s after 2.5 s``."""
    return (f"not settled{' ' + where if where else ''}, {report['settled_fraction'] * 100:.1f}% of the vertices "
            f"slower than {settings.settle_speed * 100:.0f} cm/s after {report['simulated_seconds']:.1f} s")


def _tick(timings, key, start):
    if timings is not None:
        timings[key] = timings.get(key, 0.0) + time.perf_counter() - start


def correct_and_untangle(outer, inners, clearance, max_iterations, rings, timings=None):
    """Push ``outer`` outside ``inners`` (:func:`correct_layer`), then untangle what the push
    folded; repeat (the untangling can pull cloth back in) until a round folds nothing.
    Returns ``(Surface, Correction of the first round, untangle rounds, folds after the push,
    self-intersecting faces of the returned surface)`` (the last count is the untangling's own
    test of the returned vertices)."""
    first, untangle_rounds, folds, left = None, 0, 0, 0
    for _ in range(CLEAN_ROUNDS):
        start = time.perf_counter()
        result = correct_layer(outer, inners, clearance, max_iterations=max_iterations, rings=rings)
        _tick(timings, "correction", start)
        first = first or result
        start = time.perf_counter()
        # the push's displacement is smoothed where it folded the cloth, against the shape it
        # pushed (smoothing the positions flattened the cloth: 4.2 cm on a shirt whose push was
        # 1.6 cm); where that leaves a fold (the shape folded already), the positions are smoothed
        tangle = untangle(result.vertices, outer.faces, reference=outer.vertices)
        if tangle.faces_after:
            tangle = untangle(result.vertices, outer.faces)
        _tick(timings, "untangle after correction", start)
        folds = max(folds, tangle.faces_before)
        untangle_rounds += tangle.rounds
        left = tangle.faces_after
        outer = outer.with_vertices(tangle.vertices)
        if tangle.faces_before == 0:
            break
    return outer, first, untangle_rounds, folds, left


def shape_change(vertices, skinned, edges):
    """How far a layer moved from its plain skinned copy: displacement mean, 95th percentile and
    max (m), and
    edge stretch ``|l - l_skinned| / l_skinned`` mean and max (the denominator at least a quarter
    of the median edge, so that sliver edges at the cuts do not dominate), and the displacement's
    gradient along the cloth, ``|d_a - d_b| / l_skinned`` over the edges (max and 95th
    percentile; 0 for a rigid shift, large at a spike)."""
    displacement = vertices - skinned
    moved = np.linalg.norm(displacement, axis=1)
    length = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
    reference = np.linalg.norm(skinned[edges[:, 0]] - skinned[edges[:, 1]], axis=1)
    floor = np.maximum(reference, 0.25 * np.median(reference))
    stretch = np.abs(length - reference) / floor
    gradient = np.linalg.norm(displacement[edges[:, 0]] - displacement[edges[:, 1]], axis=1) / floor
    return {"displacement_mean_m": float(moved.mean()), "displacement_p95_m": float(np.percentile(moved, 95)),
            "displacement_max_m": float(moved.max()),
            "displacement_gradient_max": float(gradient.max()),
            "displacement_gradient_p95": float(np.percentile(gradient, 95)),
            "stretch_mean": float(stretch.mean()), "stretch_max": float(stretch.max())}


def correct_outfit(job, clearance=CLEARANCE, max_iterations=60, rings=6, reject_self_intersections=True,
                   timings=None, drape=None, making=None, keep=None):
    """Correct one outfit inside out, untangle every layer, measure every covering pair.

    ``drape``: the :class:`~lgnprep.garments.drape.DrapeSettings` of the layered drape
    (``combine.posing: drape``): the corrected outfit is then draped as one
    (:mod:`lgnprep.outfits.layered`), every layer checked, and corrected again as the last guard,
    whose displacement is recorded. None: the paper's path (skinning and the correction alone).

    Returns ``(vertices per layer, record)``; ``record["status"]`` is ``"ok"`` or
    ``"rejected"`` with ``record["reason"]``: a covering pair still penetrating, a draped layer
    outside the cloth limits, or (with ``reject_self_intersections``) a garment still
    intersecting itself. ``timings``: seconds per step are added to it.

    ``making``: the same outfit draped in the making pose (``{"vertices": per layer, "record":
    its drape record, "problems": its problems}``): the outfit is then draped by moving the body
    from there into the job's pose (:func:`_drape_into_pose`), or rejected if that drape failed.
    None: draped from the job's own (skinned, corrected) start. ``keep``: a dict that is given
    the draped vertices per layer (``"draped"``, before the guard).
    """
    with shared_work():  # the verification reads what the correction computed on the same bytes
        return _correct_outfit(job, clearance, max_iterations, rings, reject_self_intersections, timings, drape,
                               making, keep)


def _correct_layers(surfaces, pairs, clearance, max_iterations, rings, timings, body_clearance=None):
    """Every garment pushed outside the layers it covers, inside out (``surfaces`` replaced);
    returns ``(corrections, folds after)`` per layer (None for the body). ``body_clearance``: the
    clearance from the body (layer 0) where it differs from ``clearance``."""
    corrections, folds_after = [None], [None]
    for j in range(1, len(surfaces)):
        covered = [i for (outer, i) in pairs if outer == j]
        inners = [surfaces[i] for i in covered]
        wanted = clearance if body_clearance is None else [body_clearance if i == 0 else clearance for i in covered]
        surfaces[j], result, rounds, folds, left = correct_and_untangle(surfaces[j], inners, wanted,
                                                                       max_iterations, rings, timings)
        corrections.append((result, rounds, folds))
        folds_after.append(left)
    return corrections, folds_after


def _drape_outfit(job, surfaces, pairs, settings, correction, timings):
    """The layered drape (:mod:`lgnprep.outfits.layered`), inside out: layer ``j`` is pushed
    outside the layers it covers as they were draped (``correction``: the arguments of
    :func:`correct_and_untangle` after the inners), then draped on the body together with them
    (all of them move: the inner ones take the outer one's weight). ``surfaces`` are replaced by
    the draped layers, set off the body;
    returns ``(record of the drape, problems)``: every layer checked against the cloth limits,
    the whole outfit started again at rest (nothing held but the waists)."""
    layers = job.layers
    body = (layers[0]["vertices"], layers[0]["faces"])
    patterns = [layers[k]["pattern"][0] for k in range(1, len(layers))]
    names = [f"layer {k} ({layers[k]['name']})" for k in range(1, len(layers))]
    stages, problems, cinched = [], [], {}
    # every pose of the combination starts from this drape: a stage may settle for longer (the
    # settle rule stops it as soon as it is at rest, so a settled one costs no more)
    settings = dataclasses.replace(settings, max_seconds=MAKING_SECONDS_FACTOR * settings.max_seconds)
    for j in range(1, len(layers)):
        start = time.perf_counter()
        if j > 1:  # the layers under it moved: push it outside them as they now lie
            held = held_vertices(surfaces[j].vertices, layers[j]["faces"], layers[j]["category"])
            if len(held):
                # a held waist starts where it was carried to, not where the first correction (against
                # the inner layers before they were draped) pushed it: held, it cannot give, and over a
                # loose shirt that push stretched the skirt's waist ring to 1.04-2.0 times its length;
                # the tucked garment is gathered under it instead, and kept off the body
                surfaces[j] = surfaces[j].with_vertices(np.asarray(layers[j]["vertices"], np.float64))
                _cinch_under(surfaces, [i for (outer, i) in pairs if outer == j and i > 0], held,
                             (surfaces[j].vertices, layers[j]["faces"]),
                             2.0 * settings.particle_radius + correction[0], correction, timings, cinched)
            inners = [surfaces[i] for (outer, i) in pairs if outer == j]
            surfaces[j] = _correct_held(surfaces[j], inners, held, correction, timings)
        _tick(timings, "correction", start)
        start = time.perf_counter()
        scene = outfit_scene([(surfaces[k].vertices, layers[k]["faces"], layers[k]["category"])
                              for k in range(1, j + 1)], patterns[:j], body)
        draped, simulation = drape_layers(scene, settings)
        _tick(timings, "layered drape", start)
        for k in range(1, j + 1):  # every layer of the stage moved, not only the new one
            surfaces[k] = surfaces[k].with_vertices(draped[k - 1])
        stages.append(simulation)
        if not simulation["settled"]:
            problems.append(f"{names[j - 1]}: {_unsettled(simulation, settings)}")
    record, checked = _check_drape(job, surfaces, settings, timings)
    record["stages"] = stages
    record["cinched"] = {str(k): n for k, n in sorted(cinched.items())}
    return record, problems + checked


def _cinch_under(surfaces, inner, held, cover, gap, correction, timings, cinched):
    """The layers ``inner`` (indices into ``surfaces``) gathered under a held waist (``cover``:
    the garment's vertices and faces, ``held``: its waist's vertices; :func:`cinch`), then pushed back
    outside the body (``surfaces[0]``) where that drew them in; ``cinched`` counts the vertices
    moved per layer."""
    for i in inner:
        vertices, moved = cinch(surfaces[i].vertices, cover[0][held], gap, cover, CINCH_BAND, CINCH_DEPTH, CINCH_MOST)
        if moved:
            cinched[i] = cinched.get(i, 0) + moved
            surfaces[i] = correct_and_untangle(surfaces[i].with_vertices(vertices), [surfaces[0]], *correction,
                                               timings)[0]


def _check_drape(job, surfaces, settings, timings):
    """Every draped layer of ``surfaces`` checked on the job's body (:func:`check_layers`) and set
    off it (``surfaces`` replaced); returns ``(record, problems)``."""
    layers = job.layers
    body = (layers[0]["vertices"], layers[0]["faces"])
    patterns = [layers[k]["pattern"][0] for k in range(1, len(layers))]
    names = [f"layer {k} ({layers[k]['name']})" for k in range(1, len(layers))]
    start = time.perf_counter()
    scene = outfit_scene([(surfaces[k].vertices, layers[k]["faces"], layers[k]["category"])
                          for k in range(1, len(layers))], patterns, body)
    cleared, reports, checked = check_layers(scene, [c.vertices for c in scene.cloths], settings, names)
    _tick(timings, "drape checks", start)
    for k, vertices in enumerate(cleared, start=1):
        surfaces[k] = surfaces[k].with_vertices(vertices)
    record = {"layers": [None] + [dict(report, pattern_graded=bool(layers[k]["pattern"][1]))
                                  for k, report in enumerate(reports, start=1)]}
    return record, checked


#: How much farther out than the correction's push a held waist is widened (m): none. Widened
#: by the cloth's contact thickness too (8 mm), the walk's skirt stretched to a p95 of 1.14.
RING_MARGIN = 0.0

#: How many times ``drape_seconds`` each stage of the making pose's drape may take to settle:
#: a combination's poses all start from it. The demo's A-line skirt over a short shirt (o0011)
#: had 90.1% of its vertices at rest after 2.5 s (its back still sliding over the seat at 3-9
#: cm/s), and lost both of its outfits; it settles within the 5 s.
MAKING_SECONDS_FACTOR = 2.0

#: Simulated seconds the body takes to move from the making pose into the outfit's pose.
MOTION_SECONDS = 1.0


def _circular(values, window, reduce):
    """``reduce`` (np.max or np.mean) over a window of ``window`` neighbours either side, around
    a closed loop."""
    shifted = np.stack([np.roll(values, k) for k in range(-window, window + 1)])
    return reduce(shifted, axis=0)


def widen_ring(ring, corrected, margin, window=3):
    """A held waist ``ring (W, 3)`` that the correction pushed out to ``corrected``, pushed out
    instead as a smooth bulge: each vertex moved out from the ring's centre, in the horizontal
    plane, at least as far as the correction moved it plus ``margin`` (in use: none,
    :data:`RING_MARGIN`), the pushes spread over ``window`` neighbours either side along the ring
    and smoothed. A held ring the correction kinked stretched the faces beside it 3-5 times; one
    widened as a whole (by its largest push) stretched the skirt's p95 to 1.14-1.22."""
    centre = ring.mean(axis=0)
    radial = ring[:, [0, 2]] - centre[[0, 2]]
    radius = np.maximum(np.linalg.norm(radial, axis=1), 1e-9)
    unit = radial / radius[:, None]
    pushed = np.einsum("ij,ij->i", corrected[:, [0, 2]] - ring[:, [0, 2]], unit)
    if pushed.max() <= 0.0:
        return ring
    order = np.argsort(np.arctan2(unit[:, 1], unit[:, 0]))  # a waist ring goes once round its centre
    need = np.where(pushed > 0.0, pushed + margin, 0.0)[order]
    spread = _circular(_circular(_circular(need, window, np.max), window, np.mean), window, np.mean)
    out = np.empty_like(spread)
    out[order] = np.maximum(spread, need)
    widened = ring.copy()
    widened[:, [0, 2]] = ring[:, [0, 2]] + unit * out[:, None]
    return widened


#: A tucked garment is gathered under the held waist that covers it (the making drape): its cloth
#: from CINCH_BAND above the waist ring down to CINCH_DEPTH below it is drawn in under the cover
#: (smoothstepped to none at both ends).
CINCH_BAND = 0.04
CINCH_DEPTH = 0.25
#: and by at most this much (m): a loose shirt gathered by 7.5 cm under a fitted skirt's waist
#: sprang back through the skirt in the drape (o0011 of the demo plan); the held waist is widened
#: over what is left
CINCH_MOST = 0.03


def _smooth(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def cinch(vertices, ring, gap, cover=None, band=CINCH_BAND, depth=CINCH_DEPTH, most=CINCH_MOST):
    """``vertices`` of a garment under a held waist ``ring (W, 3)`` (a loop round the body) drawn
    in, in the horizontal plane towards the ring's centre: at the ring's height and above it to at
    most the ring's radius at their angle less ``gap`` (interpolated round the ring); below it, to
    at most the first hit of that horizontal ray on ``cover`` ((vertices, faces): the garment the
    ring belongs to) less ``gap``. Fully from the ring's height down to ``depth`` below it less
    4 cm, smoothly to none at ``band`` above it and at ``depth`` below it; where the ray misses
    the cover, or meets it nearer than half the ring's radius (a pant's inner leg), nothing moves.
    What lies inside already does not move. Returns ``(vertices, moved)``.

    Without it the correction pushes the waist out over the tucked cloth instead, and a held waist
    cannot give: over a loose shirt the skirt's waist ring stretched to 1.04-2.0 times its
    pattern's length (median 1.16; o0008 of the demo plan, designed garments)."""
    vertices = np.asarray(vertices, np.float64)
    centre = ring.mean(axis=0)[[0, 2]]
    around = ring[:, [0, 2]] - centre
    angle = np.arctan2(around[:, 1], around[:, 0])
    order = np.argsort(angle)
    angle, radius, height = angle[order], np.linalg.norm(around, axis=1)[order], ring[order, 1]
    wrapped = np.concatenate([angle - 2.0 * np.pi, angle, angle + 2.0 * np.pi])
    offset = vertices[:, [0, 2]] - centre
    at = np.arctan2(offset[:, 1], offset[:, 0])
    r = np.linalg.norm(offset, axis=1)
    ring_r = np.interp(at, wrapped, np.tile(radius, 3))
    ring_y = np.interp(at, wrapped, np.tile(height, 3))
    below = ring_y - vertices[:, 1]  # > 0 below the ring
    w = np.where(below < 0.0, _smooth(1.0 + below / band), _smooth((depth - below) / 0.04))
    limit = ring_r.copy()
    under = np.flatnonzero((below > 0.0) & (w > 0.0) & (r > 1e-6))
    if cover is not None and len(under):
        origins = np.c_[np.full(len(under), centre[0]), vertices[under, 1], np.full(len(under), centre[1])]
        directions = np.c_[offset[under, 0], np.zeros(len(under)), offset[under, 1]] / r[under, None]
        hit = first_hit_distances(cover[0], cover[1], origins, directions, 2.0 * ring_r[under] + 0.5)
        missed = ~np.isfinite(hit) | (hit < 0.5 * ring_r[under])
        w[under[missed]] = 0.0
        limit[under[~missed]] = hit[~missed]
    elif len(under):
        w[under] = 0.0
    inward = w * np.minimum(np.maximum(0.0, r - np.maximum(limit - gap, 0.0)), most)
    moved = inward > 1e-9
    out = vertices.copy()
    scale = (r[moved] - inward[moved]) / r[moved]
    out[np.ix_(moved, [0, 2])] = centre + offset[moved] * scale[:, None]
    return out, int(moved.sum())


def _correct_held(surface, inners, held, correction, timings):
    """``surface`` pushed outside ``inners`` (:func:`correct_and_untangle` with ``correction``),
    its ``held`` vertices (a waist loop) widened as one smooth bulge (:func:`widen_ring`) instead
    of kinked by the correction's bumps."""
    ring = surface.vertices[held]
    surface = correct_and_untangle(surface, inners, *correction, timings)[0]
    if len(held):
        vertices = surface.vertices.copy()
        vertices[held] = widen_ring(ring, vertices[held], RING_MARGIN)
        surface = surface.with_vertices(vertices)
    return surface


def _drape_into_pose(job, surfaces, pairs, making, settings, correction, timings, motion_seconds=MOTION_SECONDS):
    """The layered drape in the job's pose, from the outfit as draped in the making pose
    (``making``: vertices per layer, the body first and None) on the same body: the whole outfit,
    its layers as they lie on one another, carried into the pose by its body moving there over
    ``motion_seconds`` (:func:`~lgnprep.outfits.posing.body_motion`: contact and friction carry
    the cloth, a waist held to the body point under it), left to settle, and checked
    (:func:`_check_drape`). An outfit that does not pass is draped again in stages
    (:func:`_drape_into_pose_in_stages`), and its record keeps why (``together_problems``).

    ``surfaces`` are replaced; returns ``(record, problems)``."""
    layers = job.layers
    patterns = [layers[k]["pattern"][0] for k in range(1, len(layers))]
    body = (layers[0]["vertices"], layers[0]["faces"])
    start = time.perf_counter()
    frames = max(1, int(round(motion_seconds * settings.fps)))
    motion = body_motion(job.body["phenotype"], MAKING_POSE, job.pose, frames)
    _tick(timings, "body motion", start)
    if len(layers) > 2:
        start = time.perf_counter()
        scene = outfit_scene([(making[k], layers[k]["faces"], layers[k]["category"]) for k in range(1, len(layers))],
                             patterns, body, motion=motion)
        (draped,), (report,) = simulate_scenes([scene], settings)
        _tick(timings, "layered drape", start)
        carried = [surfaces[k].with_vertices(draped[k - 1]) for k in range(1, len(layers))]
        unsettled = [] if report["settled"] else [_unsettled(report, settings, "in the pose")]
        tried = [surfaces[0]] + carried
        record, checked = _check_drape(job, tried, settings, timings)
        if not unsettled + checked:
            surfaces[1:] = tried[1:]
            record["stages"] = [report]
            record["from_pose"] = MAKING_POSE
            record["carried"] = "together"
            return record, []
        record, problems = _drape_into_pose_in_stages(job, surfaces, pairs, making, settings, correction, timings,
                                                      motion)
        record["together_problems"] = unsettled + checked
        return record, problems
    return _drape_into_pose_in_stages(job, surfaces, pairs, making, settings, correction, timings, motion)


def _drape_into_pose_in_stages(job, surfaces, pairs, making, settings, correction, timings, motion):
    """The layered drape in the job's pose in stages (:func:`_drape_into_pose`'s fallback, and the
    drape of a one-garment outfit), the body moving as ``motion`` (frames):

    1. each garment alone carried into the pose by its body and left to settle; the garments in
       one model, laid apart;
    2. inside out, each garment pushed outside the ones it covers (``correction``: the arguments
       of :func:`correct_and_untangle` after the inners);
    3. the whole outfit draped together on the posed body, every layer resting on those under it.

    ``surfaces`` are replaced; returns ``(record, problems)``."""
    layers = job.layers
    names = [f"layer {k} ({layers[k]['name']})" for k in range(1, len(layers))]
    patterns = [layers[k]["pattern"][0] for k in range(1, len(layers))]
    body = (layers[0]["vertices"], layers[0]["faces"])
    start = time.perf_counter()
    scenes = [outfit_scene([(making[k], layers[k]["faces"], layers[k]["category"])], [patterns[k - 1]], body,
                           motion=motion) for k in range(1, len(layers))]
    moved, reports = simulate_scenes(scenes, settings)
    _tick(timings, "layered drape", start)
    problems = []
    for k, (pieces, report) in enumerate(zip(moved, reports), start=1):
        surfaces[k] = surfaces[k].with_vertices(pieces[0])
        if not report["settled"]:
            problems.append(f"{names[k - 1]}: {_unsettled(report, settings, 'in the pose')}")
    start = time.perf_counter()
    for j in range(2, len(layers)):
        inners = [surfaces[i] for (outer, i) in pairs if outer == j]
        surfaces[j] = _correct_held(surfaces[j], inners, scenes[j - 1].cloths[0].pinned, correction, timings)
    _tick(timings, "correction", start)
    start = time.perf_counter()
    together = None
    if len(layers) > 2:
        scene = outfit_scene([(surfaces[k].vertices, layers[k]["faces"], layers[k]["category"])
                              for k in range(1, len(layers))], patterns, body)
        draped, together = drape_layers(scene, settings)
        for k in range(1, len(layers)):
            surfaces[k] = surfaces[k].with_vertices(draped[k - 1])
        if not together["settled"]:
            problems.append(_unsettled(together, settings, "together in the pose"))
    _tick(timings, "layered drape", start)
    record, checked = _check_drape(job, surfaces, settings, timings)
    record["stages"] = reports + ([together] if together else [])
    record["from_pose"] = MAKING_POSE
    record["carried"] = "in stages" if len(layers) > 2 else "together"  # one garment: carried as the outfit
    return record, problems + checked


def _correct_outfit(job, clearance, max_iterations, rings, reject_self_intersections, timings, drape, making=None,
                    keep=None):
    layers = job.layers
    for layer in layers[1:]:
        problem = _orientation_problem(layer, layers[0])
        if problem:
            raise LgnprepError(problem)
    surfaces = [Surface(layer["vertices"], layer["faces"], closed=(k == 0)) for k, layer in enumerate(layers)]
    pairs = [tuple(p) for p in job.covers]
    start = time.perf_counter()
    before = {pair: penetration(surfaces[pair[0]], surfaces[pair[1]]) for pair in pairs}
    _tick(timings, "verification", start)
    corrections, folds_after = _correct_layers(surfaces, pairs, clearance, max_iterations, rings, timings)
    reasons, draping = [], None
    references = [layer.get("skinned") for layer in layers]
    if drape is not None and making is not None and making["problems"]:
        reasons.extend(f"in the making pose ({MAKING_POSE}): {problem}" for problem in making["problems"])
    elif drape is not None and all(layer["pattern"][0] is not None for layer in layers[1:]):
        start_shapes = [s.vertices for s in surfaces]
        if making is None:
            draping, problems = _drape_outfit(job, surfaces, pairs, drape, (clearance, max_iterations, rings), timings)
        else:
            draping, problems = _drape_into_pose(job, surfaces, pairs, making["vertices"], drape,
                                                 (clearance, max_iterations, rings), timings)
            draping["making_pose"] = making["record"]
        if keep is not None:
            keep["draped"] = [None] + [s.vertices for s in surfaces[1:]]
        reasons.extend(problems)
        draping["start_correction"] = [None] + [
            shape_change(start_shapes[k], layers[k]["skinned"], surfaces[k].edges)
            for k in range(1, len(layers))]
        references = [s.vertices for s in surfaces]  # the guard's displacement is measured from the drape
        # the draped layers are checked for the body and set off it (BODY_CLEARANCE): the guard
        # keeps that set-off from the body (at 3 mm it bridged the armpit's crease, stretching a
        # short sleeve's faces 2.3-2.6 times) and the clearance between garments
        corrections, folds_after = _correct_layers(surfaces, pairs, clearance, max_iterations, rings, timings,
                                                   body_clearance=min(clearance, BODY_CLEARANCE))
        draping["problems"] = problems
        for k in range(1, len(layers)):  # what is written, after the guard, against the pattern it was draped from
            written = stretch_summary(surfaces[k].vertices, layers[k]["faces"], layers[k]["pattern"][0])
            draping["layers"][k]["written_stretch"] = written
            reasons.extend(f"layer {k} ({layers[k]['name']}) as written: {problem}"
                           for problem in stretch_problems(written, OUTFIT_LIMITS))
    start = time.perf_counter()
    after = {pair: penetration(surfaces[pair[0]], surfaces[pair[1]]) for pair in pairs}
    _tick(timings, "verification", start)

    for pair, report in after.items():
        if report.penetration_m >= PENETRATION_TOLERANCE or report.crossings:
            reasons.append(f"penetration {report.penetration_m * 1000:.2f} mm, {report.crossings} crossing "
                           f"edges between layers {pair[0]} and {pair[1]} after correction")
    for k in range(1, len(layers)):
        if reject_self_intersections and folds_after[k]:
            reasons.append(f"layer {k} ({layers[k]['name']}) folds through itself: {folds_after[k]} "
                           "self-intersecting faces after correction")
    record = {
        "id": job.id,
        "status": "rejected" if reasons else "ok",
        "reason": "; ".join(reasons) or None,
        "combination": job.combination,
        "categories": [layer["category"] for layer in layers],
        "pairs": [
            {"pair": list(pair), "categories": [layers[pair[0]]["category"], layers[pair[1]]["category"]],
             "before": before[pair].as_dict(), "after": after[pair].as_dict()}
            for pair in pairs
        ],
        "correction": [None] + [
            {"iterations": c.iterations, "moved_vertices": c.moved_vertices,
             "max_displacement_m": c.max_displacement_m, "converged": c.converged,
             **layers[k]["posing"], "folded_by_correction": folds, "untangle_rounds_after_correction": rounds,
             "self_intersecting_faces": folds_after[k],
             "shape_change": shape_change(surfaces[k].vertices, references[k], surfaces[k].edges)}
            for k, (c, rounds, folds) in enumerate(corrections[1:], start=1)
        ],
        "posing": "skin" if draping is None else "drape",
    }
    if draping is not None:
        record["drape"] = draping
    changes = [c["shape_change"] for c in record["correction"][1:]]
    record["displacement"] = {"max_m": max(c["displacement_max_m"] for c in changes),
                              "gradient_max": max(c["displacement_gradient_max"] for c in changes)}
    return [s.vertices for s in surfaces], record


def _outfit_json(job, record, clearance):
    layers = []
    for k, layer in enumerate(job.layers):
        entry = {"index": k, "category": layer["category"], "name": layer["name"],
                 "mesh": mesh_name(k, layer["category"]),
                 "source": layer["source"], "sha256": layer["sha256"]}
        for key in ("variant", "licence", "library_path", "fabric"):
            if layer.get(key) is not None:
                entry[key] = layer[key]
        if layer.get("uv") is not None:
            entry["uv"] = uv_name(k, layer["category"])
        if record.get("posing") == "drape" and layer.get("pattern", (None, False))[1]:
            entry["pattern"] = pattern_name(k, layer["category"])  # graded for this body: draped from it
        entry["correction"] = record["correction"][k]
        layers.append(entry)
    appearance = dict(job.appearance, hair=dict(job.appearance["hair"], mesh=HAIR))
    return {
        "id": job.id,
        "lgnprep_version": __version__,
        "conventions": conventions.as_attributes(),
        "combination": job.combination,
        "layers": layers,
        "covers": [list(pair) for pair in job.covers],
        "pose": job.pose,
        "body": job.body,
        "appearance": appearance,
        "seed": job.seed,
        "outfit_seed": job.outfit_seed,
        "clearance_m": clearance,
        "penetration_m": [{"pair": p["pair"], "value": p["after"]["penetration_m"],
                           "before": p["before"]["penetration_m"], "crossings": p["after"]["crossings"],
                           "min_gap": p["after"]["min_gap_m"]} for p in record["pairs"]],
    }


#: Seconds of work per outfit (a log: timings differ between runs, the outfits do not).
SECONDS_FILE = COMBINE_SECONDS


def run_job(job, out, clearance=CLEARANCE, max_iterations=60, rings=6, preview=True,
            reject_self_intersections=True, drape=None, verify=None, making=None, keep=None):
    """Worker: correct (and with ``drape``, drape), verify and write one outfit (folder, or a
    rejection record). ``verify``: the covering check of the written layers,
    ``verify(meta, layers, seed) -> (rows, problems)`` (:func:`lgnprep.fields.inspect.outfit_covering`,
    which the caller gives: the outfits know nothing of the field stage), an outfit with a
    problem rejected; None for none. ``making``, ``keep``: as :func:`correct_outfit`'s."""
    start = time.perf_counter()
    out = Path(out)
    vertices, record = correct_outfit(job, clearance, max_iterations, rings, reject_self_intersections, drape=drape,
                                      making=making, keep=keep)
    if record["status"] == "ok" and verify is not None:
        layers = [Layer(layer["name"], layer["category"], v, layer["faces"]) for layer, v in zip(job.layers, vertices)]
        record["covering_check"], problems = verify(_outfit_json(job, record, clearance), layers,
                                                    stage_seed("fields", job.seed, job.id))
        if problems:
            record.update(status="rejected", reason="; ".join(problems))
    if record["status"] != "ok":
        write_text(out / REJECTED / f"{job.id}.json", json.dumps(record, indent=1))
        return dict(record, seconds=time.perf_counter() - start)
    with atomic_folder(out / job.id, META) as tmp:
        meta = _outfit_json(job, record, clearance)
        write_outfit(tmp, meta, vertices, [layer["faces"] for layer in job.layers],
                     uv=[layer.get("uv") for layer in job.layers], hair=job.hair)
        for entry, layer in zip(meta["layers"], job.layers):
            if "pattern" in entry:
                np.save(tmp / entry["pattern"], np.asarray(layer["pattern"][0], np.float64))
        if preview:
            write_preview(tmp / "preview.png", job, vertices)
        (tmp / COMBINE_RECORD).write_text(json.dumps(record, indent=1))
    return dict(record, seconds=time.perf_counter() - start)


#: The posing caches of this process (a worker's, or the main process's when serial).
_POSING = None


def _load_posing():
    """This process's posing caches, made (and the body model loaded) on first use; returns
    ``(posing, seconds it took now)``."""
    global _POSING
    if _POSING is not None:
        return _POSING, 0.0
    begin = time.perf_counter()
    _POSING = Posing()
    load_body_model()
    return _POSING, time.perf_counter() - begin


def run_spec(spec, out, making=None, keep=None, **options):
    """Worker: pose one outfit (:func:`pose_job`, with this process's caches), then
    :func:`run_job`; its seconds include the posing. The first outfit of a process also loads
    the body model (its caches, the anny model and its topology): those seconds are returned
    apart, as ``setup_seconds``, since a process pays them once however many outfits it makes."""
    posing, setup = _load_posing()
    start = time.perf_counter()
    job = pose_job(spec, posing)
    posed = time.perf_counter() - start
    record = run_job(job, out, making=making, keep=keep, **options)
    return dict(record, seconds=record["seconds"] + posed, setup_seconds=setup)


def making_drape(spec, **options):
    """The layered drape of ``spec``'s outfit in the making pose (not written): ``({"vertices",
    "record", "problems"}, seconds, seconds of loading the body model)``; the first is None when its
    garments cannot be draped."""
    posing, setup = _load_posing()
    start = time.perf_counter()
    job = pose_job(making_spec(spec), posing)
    keep = {}
    options = {k: options[k] for k in ("clearance", "max_iterations", "rings", "reject_self_intersections", "drape")}
    _, record = correct_outfit(job, keep=keep, **options)
    seconds = time.perf_counter() - start
    return (_making(record, keep) if "draped" in keep else None), seconds, setup


def _making(record, keep):
    return {"vertices": keep["draped"], "record": {"id": record["id"], "stages": record["drape"]["stages"]},
            "problems": record["drape"]["problems"]}


def run_specs(specs, out, **options):
    """Worker: every pose of one outfit (``specs``, one combination on one body). With the
    layered drape, the outfit is draped once in the making pose (the pose among ``specs``, or
    apart) and every other pose is draped from it by moving the body (:func:`_drape_into_pose`);
    the making drape's seconds are shared out over the poses. Returns a record per spec."""
    drape = options.get("drape")
    making, shared, setup, records, tried = None, 0.0, 0.0, {}, False
    ordered = sorted(specs, key=lambda spec: spec.pose != MAKING_POSE)  # the making pose's own outfit first
    for spec in ordered:
        if drape is not None and spec.pose != MAKING_POSE and making is None and not tried:
            making, shared, setup = making_drape(spec, **options)  # None: not drapeable, tried once
            tried = True
        keep = {} if drape is not None and spec.pose == MAKING_POSE else None
        record = run_spec(spec, out, making=making if spec.pose != MAKING_POSE else None, keep=keep, **options)
        if keep and "draped" in keep and record.get("drape"):
            making = _making(record, keep)
        records[spec.id] = record
    posed = [spec.id for spec in specs if spec.pose != MAKING_POSE]
    for key in posed:
        records[key]["seconds"] += shared / len(posed)
    first = records[ordered[0].id]
    first["setup_seconds"] = first.get("setup_seconds", 0.0) + setup
    return [records[spec.id] for spec in specs]


def write_preview(path, job, vertices):
    """Front and side view of the outfit: the body in its skin tone with its hair, garments in
    their fabrics (or their category colours)."""
    from lgnprep.viz.meshes import contact_sheet

    meshes = []
    for k, (v, layer) in enumerate(zip(vertices, job.layers)):
        if k == 0:
            colour = job.appearance["skin_rgb"]
        elif layer.get("fabric") and layer.get("uv") is not None:
            colour = face_colours(layer["fabric"], layer["uv"])
        else:
            colour = preview_rgb(layer["category"])
        meshes.append((v, layer["faces"], colour))
    meshes.append((*job.hair, job.appearance["hair"]["rgb"]))
    title = f"{job.id}: {' < '.join(layer['category'] for layer in job.layers)}"
    contact_sheet(path, [(title, meshes)], views=("front", "side"), panel=3.0)


def outfit_drape_settings(config):
    """The :class:`~lgnprep.garments.drape.DrapeSettings` of the layered drape of ``config`` (a
    :class:`~lgnprep.config.CombineConfig`), or None for ``posing: skin``."""
    if config.posing == "skin":
        return None
    return DrapeSettings(max_seconds=config.drape_seconds, min_seconds=min(0.5, config.drape_seconds))


def existing_record(out, outfit_id):
    """The record of an outfit already finished in ``out`` (written or rejected), else None."""
    out = Path(out)
    for path in (out / outfit_id / COMBINE_RECORD, out / REJECTED / f"{outfit_id}.json"):
        if path.exists():
            try:
                return json.loads(path.read_text())
            except json.JSONDecodeError:
                return None
    return None


def combine(library, out, config=None, seed=0, workers=1, log=print, threads=0, verify=None, **options):
    """Plan, run (skipping finished outfits) and summarise; returns the list of records.

    ``verify``: the covering check of each outfit before it is written (:func:`run_job`), or None.

    ``config``: a :class:`~lgnprep.config.CombineConfig` (default: its defaults); ``options``
    override any of its keys (``rules_path`` is accepted for ``rules``). The resolved config is
    written to ``OUT/combine_config.yaml``.
    """
    if "rules_path" in options:
        rules = options.pop("rules_path")
        options["rules"] = None if rules is None else str(rules)
    base = (config or CombineConfig()).as_dict()
    config = CombineConfig.from_dict({**base, **options}, "combine")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(out, log)
    jobs = plan_specs(library, config.poses, config.count, seed, parse_body_params(config.body_params),
                      config.rules, log)
    write_text(out / CONFIG_FILE, yaml.safe_dump({"combine": config.as_dict(), "seed": seed,
                                                 "garments": str(library)}, sort_keys=False))
    records = {}
    for job in jobs:
        done = existing_record(out, job.id)
        if done is not None:
            records[job.id] = done
    todo = [job for job in jobs if job.id not in records]
    for job in todo:  # a folder of that name that lgnprep did not write is refused before any work
        check_replaceable(out / job.id, META)
    if records:
        log(f"{len(records)} outfits already finished in {out}: skipped")
    options = dict(clearance=config.clearance, max_iterations=config.max_iterations, rings=config.rings,
                   preview=config.preview, reject_self_intersections=config.reject_self_intersections,
                   drape=outfit_drape_settings(config), verify=verify if config.covering_check else None)
    # one task per outfit (its poses, which share the making-pose drape), the largest first
    # (garment faces), so that no worker is left with a big one at the end
    groups = {}
    for job in todo:
        groups.setdefault(making_spec(job).id, []).append(job)
    tasks = [(f"{key[:-len(MAKING_POSE) - 1]} ({len(group)} pose{'s' if len(group) > 1 else ''})",
              functools.partial(run_specs, **options), (group, out))
             for key, group in sorted(groups.items(), key=lambda item: -item[1][0].garment_faces)]
    # the layered drape's kernels compiled on their own, beside anny's build (lgnprep.garments.warm)
    warming = warm.start() if tasks and options["drape"] is not None else None
    if tasks:
        ensure_model_cache(log)  # once, here, before the workers start
    # a task returns when all its poses are done; each pose is counted as soon as its record is
    # on disk (the worker writes it), so that 7 poses do not sit at 0/70 for a quarter of an hour
    counted, counting = set(), threading.Lock()

    def count(record):
        with counting:
            if record["id"] in counted:
                return None
            line = _record_line(record, len(counted) + 1, len(todo))
            counted.add(record["id"])
            return line

    def finished_on_disk():
        found = (existing_record(out, job.id) for job in todo if job.id not in counted)
        return [line for line in map(count, filter(None, found)) if line is not None]

    with make_executor(workers, threads=threads) as executor, \
            Progress(len(todo), "outfits", log, name="combine") as progress:
        progress.watch(finished_on_disk)
        for _, future in as_finished(executor, tasks, progress):
            if warming is not None and warming.finished(progress.log):
                warming = None
            for record in future.result():
                records[record["id"]] = record
                line = count(record)
                if line is not None:
                    progress.advance(line=line)
    if warming is not None:
        warming.wait(log)
    ordered = [records[job.id] for job in jobs]
    summary = summarise(ordered)
    write_text(out / COMBINE_SUMMARY, json.dumps(summary, indent=1))
    log(format_table(summary))
    timed = {r["id"]: r["seconds"] for r in ordered if "seconds" in r}
    if timed:
        setup = sum(r.get("setup_seconds", 0.0) for r in ordered)
        log(f"{len(timed)} outfits corrected in {sum(timed.values()):.1f} s of work "
            f"({np.mean(list(timed.values())):.1f} s per outfit)"
            + (f", plus {setup:.1f} s of loading the body model once per worker" if setup else ""))
    seconds = {**read_seconds(out), **timed}
    write_text(out / SECONDS_FILE, json.dumps(dict(sorted(seconds.items())), indent=1))
    return ordered


def read_seconds(out):
    """``{outfit_id: seconds of work}`` of every outfit combined into ``out`` so far (the run's
    log of costs: kept apart from the outfits and the summary, which are the same bytes on
    every run)."""
    path = Path(out) / SECONDS_FILE
    return json.loads(path.read_text()) if path.exists() else {}


def _record_line(record, number, total):
    worst = max((p["before"]["penetration_m"] for p in record["pairs"]), default=0.0)
    after = max((p["after"]["penetration_m"] for p in record["pairs"]), default=0.0)
    moved = record.get("displacement")
    return (f"  [{number}/{total}] {record['id']} {record['status']}: penetration "
            f"{worst * 1000:.1f} -> {after * 1000:.3f} mm"
            + (f", moved at most {moved['max_m'] * 100:.1f} cm (gradient {moved['gradient_max']:.2f})" if moved else "")
            + (f", {record['seconds']:.1f} s" if "seconds" in record else "")  # not in the record on disk
            + (f" ({record['reason']})" if record["reason"] else ""))


