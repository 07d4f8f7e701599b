"""``lgnprep combine``: layered outfits on the posed body, corrected and verified.

Plan (main process, :mod:`lgnprep.outfits.plan`): draw valid combinations from the library
with the rules. Work (one job per outfit, serial or in a process pool): pose the outfit
(:mod:`lgnprep.outfits.posing`), correct intersections inside out
(:mod:`lgnprep.outfits.correct`), measure every covering pair before and after, and write the
outfit folder, or a rejection record with its reason; then the summary
(:mod:`lgnprep.outfits.summary`). See ``docs/outfits.md``.
"""

import functools
import json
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
from lgnprep.garments.cloth import stretch_problems
from lgnprep.garments.drape import DrapeSettings
from lgnprep.geometry.contact import PENETRATION_TOLERANCE, Surface, penetration, shared_work
from lgnprep.geometry.untangle import untangle
from lgnprep.geometry.winding import inside_out
from lgnprep.io.atomic import atomic_folder, check_replaceable, write_text
from lgnprep.io.safety import remove_stale_temps
from lgnprep.names import COMBINE_RECORD, COMBINE_SECONDS, COMBINE_SUMMARY, REJECTED_DIR, resolved_config
from lgnprep.outfits.correct import correct_layer
from lgnprep.outfits.folder import HAIR, META, Layer, mesh_name, pattern_name, uv_name, write_outfit
from lgnprep.outfits.layered import OUTFIT_LIMITS, check_layers, drape_layers, outfit_scene, stretch_figures
from lgnprep.outfits.plan import parse_body_params, plan_specs
from lgnprep.outfits.posing import Posing, pose_job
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
    """How far a layer moved from its plain skinned copy: displacement mean and max (m), and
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
    return {"displacement_mean_m": float(moved.mean()), "displacement_max_m": float(moved.max()),
            "displacement_gradient_max": float(gradient.max()),
            "displacement_gradient_p95": float(np.percentile(gradient, 95)),
            "stretch_mean": float(stretch.mean()), "stretch_max": float(stretch.max())}


def correct_outfit(job, clearance=CLEARANCE, max_iterations=60, rings=6, reject_self_intersections=True,
                   timings=None, drape=None):
    """Correct one outfit inside out, untangle every layer, measure every covering pair.

    ``drape``: the :class:`~lgnprep.garments.drape.DrapeSettings` of the layered drape
    (``combine.posing: drape``): the corrected outfit is then draped as one
    (:mod:`lgnprep.outfits.layered`), every layer checked, and corrected again as the last guard,
    whose displacement is recorded. None: the paper's path (skinning and the correction alone).

    Returns ``(vertices per layer, record)``; ``record["status"]`` is ``"ok"`` or
    ``"rejected"`` with ``record["reason"]``: a covering pair still penetrating, a draped layer
    outside the cloth limits, or (with ``reject_self_intersections``) a garment still
    intersecting itself. ``timings``: seconds per step are added to it.
    """
    with shared_work():  # the verification reads what the correction computed on the same bytes
        return _correct_outfit(job, clearance, max_iterations, rings, reject_self_intersections, timings, drape)


def _correct_layers(surfaces, pairs, clearance, max_iterations, rings, timings):
    """Every garment pushed outside the layers it covers, inside out (``surfaces`` replaced);
    returns ``(corrections, folds after)`` per layer (None for the body)."""
    corrections, folds_after = [None], [None]
    for j in range(1, len(surfaces)):
        inners = [surfaces[i] for (outer, i) in pairs if outer == j]
        surfaces[j], result, rounds, folds, left = correct_and_untangle(surfaces[j], inners, clearance,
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
    stages, problems = [], []
    for j in range(1, len(layers)):
        start = time.perf_counter()
        if j > 1:  # the layers under it moved: push it outside them as they now lie
            inners = [surfaces[i] for (outer, i) in pairs if outer == j]
            surfaces[j] = correct_and_untangle(surfaces[j], inners, *correction, timings)[0]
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
            problems.append(f"{names[j - 1]}: not settled, {simulation['settled_fraction'] * 100:.1f}% of its vertices "
                            f"slower than {settings.settle_speed * 100:.0f} cm/s after "
                            f"{simulation['simulated_seconds']:.1f} s")
    start = time.perf_counter()
    scene = outfit_scene([(surfaces[k].vertices, layers[k]["faces"], layers[k]["category"])
                          for k in range(1, len(layers))], patterns, body)
    cleared, reports, checked = check_layers(scene, [c.vertices for c in scene.cloths], settings, names)
    _tick(timings, "drape checks", start)
    for k, vertices in enumerate(cleared, start=1):
        surfaces[k] = surfaces[k].with_vertices(vertices)
    record = {"stages": stages,
              "layers": [None] + [dict(report, pattern_graded=bool(layers[k]["pattern"][1]))
                                  for k, report in enumerate(reports, start=1)]}
    return record, problems + checked


def _correct_outfit(job, clearance, max_iterations, rings, reject_self_intersections, timings, drape):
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
    if drape is not None and all(layer["pattern"][0] is not None for layer in layers[1:]):
        start_shapes = [s.vertices for s in surfaces]
        draping, problems = _drape_outfit(job, surfaces, pairs, drape, (clearance, max_iterations, rings), timings)
        reasons.extend(problems)
        draping["start_correction"] = [None] + [
            shape_change(start_shapes[k], layers[k]["skinned"], surfaces[k].edges)
            for k in range(1, len(layers))]
        references = [s.vertices for s in surfaces]  # the guard's displacement is measured from the drape
        corrections, folds_after = _correct_layers(surfaces, pairs, clearance, max_iterations, rings, timings)
        draping["problems"] = problems
        for k in range(1, len(layers)):  # what is written, after the guard, against the pattern it was draped from
            written = stretch_figures(surfaces[k].vertices, layers[k]["faces"], layers[k]["pattern"][0])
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
            reject_self_intersections=True, drape=None, verify=None):
    """Worker: correct (and with ``drape``, drape), verify and write one outfit (folder, or a
    rejection record). ``verify``: the covering check of the written layers,
    ``verify(meta, layers, seed) -> (rows, problems)`` (:func:`lgnprep.fields.inspect.outfit_covering`,
    which the caller gives: the outfits know nothing of the field stage), an outfit with a
    problem rejected; None for none."""
    start = time.perf_counter()
    out = Path(out)
    vertices, record = correct_outfit(job, clearance, max_iterations, rings, reject_self_intersections, drape=drape)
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


def run_spec(spec, out, **options):
    """Worker: pose one outfit (:func:`pose_job`, with this process's caches), then
    :func:`run_job`; its seconds include the posing. The first outfit of a process also loads
    the body model (its caches, the anny model and its topology): those seconds are returned
    apart, as ``setup_seconds``, since a process pays them once however many outfits it makes."""
    global _POSING
    setup = 0.0
    if _POSING is None:
        begin = time.perf_counter()
        _POSING = Posing()
        load_body_model()
        setup = time.perf_counter() - begin
    start = time.perf_counter()
    job = pose_job(spec, _POSING)
    posed = time.perf_counter() - start
    record = run_job(job, out, **options)
    return dict(record, seconds=record["seconds"] + posed, setup_seconds=setup)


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
    # the largest outfits first (garment faces), so that no worker is left with a big one at the end
    tasks = [(job.id, functools.partial(run_spec, **options), (job, out))
             for job in sorted(todo, key=lambda j: -j.garment_faces)]
    if tasks:
        ensure_model_cache(log)  # once, here, before the workers start
    with make_executor(workers, threads=threads) as executor, \
            Progress(len(todo), "outfits", log, name="combine") as progress:
        for _, future in as_finished(executor, tasks, progress):
            record = future.result()
            records[record["id"]] = record
            progress.advance(line=_record_line(record, progress.done + 1, len(todo)))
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
            + f", {record['seconds']:.1f} s"
            + (f" ({record['reason']})" if record["reason"] else ""))


