"""Making garment libraries: synthesis, import of real meshes, import of MakeHuman clothes."""

import json
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from lgnprep.appearance.fabric import sample_fabric
from lgnprep.body.anny_body import check_phenotype, ensure_model_cache, make_body
from lgnprep.categories import EXPECTED_LOOPS, SLEEVED, VARIANTS, opening_counts
from lgnprep.errors import LgnprepError
from lgnprep.garments import makehuman, warm
from lgnprep.garments.library import check_variant, load_garment, save_garment
from lgnprep.garments.skinning import dense_weights, top_bones, transfer_weights
from lgnprep.garments.cloth import ClothConfig, cut_cloth, finish_cloth
from lgnprep.garments.drape import drape_batch
from lgnprep.garments.engine import at_rests, engine_version
from lgnprep.garments.place import place_on_body, rough_offset, skeleton
from lgnprep.garments.repair import boundary_loops, loop_parts, opening_name, orientation, repair_garment
from lgnprep.garments.synth import (
    CLOTH_LOOSENESS, MAKING_POSE, BodyDistance, Landmarks, check_extremities, check_garment, sample_parameters,
    synthesize,
)
from lgnprep.geometry import mesh_topology, signed_distance
from lgnprep.geometry.topology import face_components
from lgnprep.io.atomic import check_replaceable, remove_folder, write_text
from lgnprep.io.checksum import sha256_file
from lgnprep.io.mesh import MAX_FACES, load_mesh
from lgnprep.io.safety import confined, read_yaml, remove_stale_temps, safe_component
from lgnprep.names import resolved_config
from lgnprep.run.executors import as_finished, make_executor
from lgnprep.run.progress import Progress
from lgnprep.run.seeds import derive_seed

#: The resolved config of ``garments synth``, written beside the library.
CONFIG_FILE = resolved_config("garments")
SYNTH_LICENCE = "CC0-1.0 (made by lgnprep on the anny body, whose MakeHuman assets are CC0)"


def _variant_fields(category, variant):
    if category in SLEEVED:
        return {"sleeve": variant}
    if category == "pant":
        return {"length": variant}
    return {}


def _body_meta(body):
    return {"model": "anny", **body.metadata, "phenotype": body.phenotype, "pose": body.pose}


def fit_report(vertices, body):
    """How a garment sits on the body: median gap, fraction and depth of vertices inside."""
    sdf = signed_distance(body.vertices, body.faces, vertices)
    return {
        "median_gap_m": float(np.median(sdf)),
        "inside_fraction": float(np.mean(sdf < 0)),
        "max_inside_depth_m": float(max(0.0, -sdf.min())),
    }


def synth_library(out, seed, count=1, spacing=0.01, phenotype=None, log=print, cloth=None, workers=1, threads=0,
                  variants=VARIANTS):
    """Synthesize ``count`` garments of every variant in :data:`VARIANTS` into ``out``.

    ``cloth``: a :class:`~lgnprep.garments.cloth.ClothConfig` (the default): each garment is cut
    from its pattern and draped (:mod:`lgnprep.garments.cloth`), ``workers`` garments at a time
    (one process each: warp's CPU kernels use one core); ``cloth=False``: the offset shells
    alone. A garment whose folder already holds the same seed and parameters is skipped
    (resume). ``variants``: the ``(category, variant)`` pairs to make (default: all). Returns
    the garment folders in order; the rejected draws and their reasons are logged and written
    to ``OUT/rejected.json``.
    """

    cloth = ClothConfig() if cloth is None else cloth
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(out, log)
    write_text(out / CONFIG_FILE, yaml.safe_dump(
        {"config": {"count": int(count), "spacing": float(spacing)}, "seed": int(seed),
         "phenotype": phenotype, "cloth": _cloth_meta(cloth)}, sort_keys=False))
    jobs = []
    for category, variant in variants:
        for index in range(count):
            garment_id = f"{category}_{variant}_{index:02d}" if variant else f"{category}_{index:02d}"
            jobs.append((garment_id, category, variant, derive_seed(seed, garment_id)))
    strata = looseness_strata(jobs, seed) if cloth else {}
    folders, rejected = {}, {}
    todo = []
    for garment_id, category, variant, item_seed in jobs:
        if _already_made(out / garment_id, item_seed, spacing, cloth, strata.get(garment_id)):
            log(f"  {garment_id}: done already, skipped")
            folders[garment_id] = out / garment_id
        else:
            check_replaceable(out / garment_id, "garment.yaml")  # before any garment is made
            todo.append(garment_id)
    # The drapes of a batch share one model (and its linear solve), so batches are planned over
    # the whole list, whatever is done already or how many workers there are: a batch with a
    # garment to make is draped whole, its made garments again (the same result) but not rewritten.
    size = max(1, int(cloth.batch)) if cloth else 1
    batches = [[(g, c, v, s, strata.get(g)) for g, c, v, s in jobs[k:k + size]] for k in range(0, len(jobs), size)]
    tasks = [(_batch_label([g for g, *_ in batch if g in todo]), make_garments,
              (str(out), batch, [g for g, *_ in batch if g in todo], seed, spacing, phenotype, cloth))
             for batch in batches if any(g in todo for g, *_ in batch)]
    # the cloth kernels compiled on their own, beside anny's build and the workers' first cuts,
    # so that the workers' drapes load them from warp's cache (lgnprep.garments.warm)
    warming = warm.start() if tasks and cloth else None
    if tasks:
        ensure_model_cache(log)  # once, here, before the workers start
    with make_executor(workers, threads=threads) as executor, \
            Progress(len(todo), "garments", log, name="garments" + (" (cloth)" if cloth else "")) as progress:
        for _, future in as_finished(executor, tasks, progress):
            if warming is not None and warming.finished(progress.log):
                warming = None
            made = future.result()
            lines = [line for _, _, mine, _ in made for line in mine] or [f"  {made[-1][0]}: finished"]
            for line in lines[:-1]:
                progress.log(line)
            progress.advance(len(made), line=lines[-1])  # a batch finishes at once: counted at once
            for garment_id, folder, _, refused in made:
                rejected.update(refused)
                if folder is not None:
                    folders[garment_id] = Path(folder)
    if warming is not None:
        warming.wait(log)
    rejected = {key: rejected[key] for g, *_ in jobs for key in sorted(rejected) if key.split(" ")[0] == g}
    for garment_id, *_ in todo:  # not made now: an earlier version of it is stale (other parameters)
        if garment_id not in folders and (out / garment_id).exists():
            remove_folder(out / garment_id, "garment.yaml")
            log(f"  {garment_id}: removed the earlier garment of that name (parameters changed, no draw made)")
    write_text(out / REJECTED_FILE, json.dumps(rejected, indent=1))
    if rejected:
        log(f"  {len(rejected)} draws rejected (reasons in {out / REJECTED_FILE})")
    return [folders[g] for g, *_ in jobs if g in folders]


def looseness_strata(jobs, seed):
    """``{garment id: (k, n)}``: the n garments of a category share its looseness range out, one
    equal part each, in a seeded order (so a library's coats range from fitted to loose, and a
    sleeve length does not decide the looseness)."""
    strata = {}
    for category in dict.fromkeys(job[1] for job in jobs):
        ids = [job[0] for job in jobs if job[1] == category]
        order = np.random.default_rng(derive_seed(seed, f"looseness-{category}")).permutation(len(ids))
        strata.update({garment_id: (int(k), len(ids)) for garment_id, k in zip(ids, order)})
    return strata


#: Draws rejected by ``garments synth`` (id and attempt -> reason), beside the library.
REJECTED_FILE = "rejected.json"


def _cloth_meta(cloth):
    """What a library's cloth depends on (recorded, and compared on resume)."""
    if not cloth:
        return None

    return {"edge_m": float(cloth.edge), "drape": cloth.drape.as_dict(), "batch": int(cloth.batch),
            "engine": engine_version(), **({"patterns": cloth.patterns} if cloth.patterns != "shell" else {})}


@lru_cache(maxsize=4)
def _making_body(phenotype_items, spacing):
    """The making-pose body and its distance grid, once per process."""
    body = make_body(dict(phenotype_items) if phenotype_items is not None else None, pose=MAKING_POSE)
    return body, BodyDistance(body, spacing=spacing)


def _batch_label(ids):
    """What a progress line names while a batch drapes: its garments."""
    return ids[0] if len(ids) == 1 else "the batch of " + ", ".join(ids)


def make_garments(out, batch, todo, seed, spacing, phenotype, cloth):
    """Task: make the garments of ``batch`` (``[(id, category, variant, item seed, stratum), ...]``)
    and write those named in ``todo``. Their drapes share one model (``drape_batch``): a round
    drapes the current draw of every garment not yet made; a draw that misses the cloth limits
    is rejected and the garment's next seeded draw goes into the next round (at most
    :data:`SYNTH_ATTEMPTS` draws). Returns ``[(id, folder or None, log lines, rejected {draw:
    reason}), ...]`` for the garments of ``todo``."""
    out = Path(out)
    body, distance = _making_body(tuple(sorted(phenotype.items())) if phenotype else None, spacing)
    marks = Landmarks.from_body(body)
    state = {g: {"first": 0, "lines": [], "rejected": {}, "folder": None} for g, *_ in batch}
    pending = [item for item in batch]
    while pending:
        cuts = []  # (item, params, cut)
        for item in pending:
            cut = _next_cut(out, item, seed, spacing, body, distance, marks, cloth, state[item[0]], item[0] in todo)
            if cut is not None:
                cuts.append((item, *cut))
        pending = []
        if not cuts:
            break
        drapes = drape_batch([cut.drape_item(body) for _, _, cut in cuts],
                             batch_settings(cloth.drape, [cut for _, _, cut in cuts]))
        rests = at_rests([cut.scene(draped, body) for (_, _, cut), (draped, _) in zip(cuts, drapes)], cloth.drape)
        for (item, params, cut), (draped, drape_report), rest in zip(cuts, drapes, rests):
            garment_id = item[0]
            mine = state[garment_id]
            try:
                vertices, faces, pattern, _, report = finish_cloth(cut, draped, drape_report, rest, body, cloth,
                                                                   garment_id)
            except LgnprepError as error:
                if _rejected_draw(mine, garment_id, params, error):
                    pending.append(item)
                continue
            _finish_garment(out, item, seed, spacing, body, params, vertices, faces,
                            mesh_topology(faces, len(vertices)), pattern, report, cloth, mine, garment_id in todo,
                            sewing=cut.sewing)
    return [(g, state[g]["folder"], state[g]["lines"], state[g]["rejected"]) for g, *_ in batch if g in todo]


def batch_settings(settings, cuts):
    """The drape settings of a batch of ``cuts``: ``settings``, its ``max_seconds`` raised to
    the longest a cut of the batch may need (:attr:`~lgnprep.garments.cloth.Cut.drape_seconds`;
    each cloth is frozen when it settles, so only an unsettled one runs on)."""
    longest = max((float(cut.drape_seconds) for cut in cuts), default=0.0)
    return settings if longest <= settings.max_seconds else replace(settings, max_seconds=longest)


def _next_cut(out, item, seed, spacing, body, distance, marks, cloth, mine, write):
    """The garment's next draw that cuts cleanly, ``(params, cut)``, or None (made already when
    there is no cloth, or no draw left). A draw whose cut fails is rejected and the next tried."""
    garment_id, category, variant, item_seed, stratum = item
    if cloth and cloth.designed(category):
        return _next_designed_cut(item, body, cloth, mine)
    while True:
        try:
            params, vertices, faces, topology = synthesize_garment(
                body, distance, category, variant, item_seed, garment_id, cloth=bool(cloth), first=mine["first"],
                stratum=stratum)
        except LgnprepError as error:
            mine["rejected"][garment_id] = str(error)
            mine["lines"].append(f"  {garment_id}: not made: {error}")
            return None
        if not cloth:
            _finish_garment(out, item, seed, spacing, body, params, vertices, faces, topology, None, None, cloth,
                            mine, write)
            return None
        try:
            return params, cut_cloth(vertices, faces, category, body, marks, cloth, garment_id,
                                     sleeved=not (category in SLEEVED and variant == "none"))
        except LgnprepError as error:
            if not _rejected_draw(mine, garment_id, params, error):
                return None


def _next_designed_cut(item, body, cloth, mine):
    """A designed garment's next draw that sews cleanly, ``(params, cut)``, or None (no draw left):
    its pattern program drawn from the body's measurements (:mod:`lgnprep.garments.design`)."""
    from lgnprep.garments.design import designed_cut

    garment_id, category, variant, item_seed, stratum = item
    while True:
        params = garment_parameters(category, variant, item_seed, mine["first"], None, True, stratum, designed=True)
        try:
            return params, designed_cut(body, _measurements(body), category, params, cloth.edge, garment_id)
        except LgnprepError as error:
            if not _rejected_draw(mine, garment_id, params, error):
                return None


_MEASURED = {}


def _measurements(body):
    """The making-pose body's measurements, once per body (:class:`lgnprep.garments.design.Measurements`)."""
    from lgnprep.garments.design import Measurements

    if id(body) not in _MEASURED:
        _MEASURED[id(body)] = (body, Measurements(body))  # the body kept: its id is not reused
    return _MEASURED[id(body)][1]


def _rejected_draw(mine, garment_id, params, error):
    """Record a rejected draw; True when another draw may be tried."""
    mine["rejected"][f"{garment_id} (draw {params['attempt']})"] = str(error)
    mine["lines"].append(f"  {garment_id}: draw {params['attempt']} {error}")
    mine["first"] = params["attempt"] + 1
    if mine["first"] >= SYNTH_ATTEMPTS:
        mine["lines"].append(f"  {garment_id}: not made: every draw was rejected")
        return False
    return True


def _finish_garment(out, item, seed, spacing, body, params, vertices, faces, topology, pattern, report, cloth, mine,
                    write, sewing=None):
    """Skinning weights, garment.yaml and the files of a made garment (when ``write``: a garment
    of the batch made already is draped again with it, the same, and not rewritten)."""
    garment_id, category, variant, item_seed, _ = item
    if not write:
        return
    bones, weights = transfer_weights(vertices, faces, body)
    meta = {
        "id": garment_id,
        "category": category,
        **_variant_fields(category, variant),
        "units": "m",
        "source": f"lgnprep garments synth (seed {seed}, item seed {item_seed})",
        "licence": SYNTH_LICENCE,
        "body": _body_meta(body),
        "seed": int(item_seed),
        "parameters": params,
        "grid_spacing_m": float(spacing),
        "boundary_loops": topology.boundary_loops,
        "fit": fit_report(vertices, body),
        **({"cloth": {**report, "config": _cloth_meta(cloth)}} if cloth else {}),
    }
    mine["folder"] = save_garment(out / garment_id, vertices, faces, meta, bones, weights, body.bone_labels,
                                  fabric=garment_fabric(item_seed), pattern=pattern, sewing=sewing)
    line = (f"  {garment_id}: {len(vertices)} vertices, {len(faces)} faces, {topology.boundary_loops} loops, "
            f"gap {meta['fit']['median_gap_m'] * 1e3:.1f} mm")
    if cloth:
        drape_report = report["drape"]
        line += (f"; {report['panels']} panels, stretch {report['stretch']['median']:.3f} "
                 f"(p95 {report['stretch']['p95']:.3f}), draped {drape_report['simulated_seconds']:.1f} s in "
                 f"{drape_report['wall_seconds']:.0f} s ({drape_report['cache']}"
                 + (f", {drape_report['batch']} draped together" if drape_report.get("batch", 1) > 1 else "") + ")")
    mine["lines"].append(line)


#: A draw whose cuts do not give a clean garment is drawn again (seeded): at most this often.
SYNTH_ATTEMPTS = 5
#: Looseness below this many grid cells is not resolved by marching cubes: raised to it.
MIN_LOOSENESS_CELLS = 0.5


def garment_parameters(category, variant, item_seed, attempt, spacing, cloth=False, stratum=None, designed=False):
    """The shape parameters of draw ``attempt`` of a garment (the looseness at least half a cell);
    a cloth garment's cut has no wrinkles (its folds are the drape's) and may be looser.
    ``designed``: the style parameters of its pattern program (:mod:`lgnprep.garments.design`)."""
    seed = item_seed if attempt == 0 else derive_seed(item_seed, f"attempt-{attempt}")
    if designed:
        from lgnprep.garments.design import design_parameters

        params = {"category": category, "variant": variant, "pattern": "designed",
                  **design_parameters(category, np.random.default_rng(seed), stratum, variant),
                  "attempt": attempt}
        if stratum is not None:
            params["shape_stratum"] = [int(stratum[0]), int(stratum[1])]
        return params
    params = sample_parameters(category, variant, np.random.default_rng(seed),
                               looseness=CLOTH_LOOSENESS if cloth else None, stratum=stratum)
    params["looseness"] = max(params["looseness"], MIN_LOOSENESS_CELLS * spacing)
    if cloth:
        params["wrinkle_amplitude"] = 0.0
        params["cut_reach"] = params["looseness"]
    if stratum is not None:
        params["looseness_stratum"] = [int(stratum[0]), int(stratum[1])]
    return dict(params, attempt=attempt)


def garment_fabric(item_seed):
    """The seeded fabric of a garment."""

    return sample_fabric(np.random.default_rng(derive_seed(item_seed, "fabric")))


def synthesize_garment(body, distance, category, variant, item_seed, name, cloth=False, first=0, stratum=None):
    """The first draw (from draw ``first`` on) that cuts into a clean garment:
    ``(params, vertices, faces, topology)``."""
    problems = []
    for attempt in range(first, SYNTH_ATTEMPTS):
        params = garment_parameters(category, variant, item_seed, attempt, distance.spacing, cloth, stratum)
        try:
            vertices, faces = synthesize(body, distance, params)
            topology = check_garment(vertices, faces, category, name)
            check_extremities(vertices, faces, body, category, variant, name)
            return params, vertices, faces, topology
        except LgnprepError as error:
            problems.append(str(error))
    raise LgnprepError(f"{name}: no clean garment in {SYNTH_ATTEMPTS} draws: " + "; ".join(problems))


def _already_made(folder, item_seed, spacing, cloth=False, stratum=None):
    meta_path = folder / "garment.yaml"
    if not meta_path.exists():
        return False
    try:
        meta = read_yaml(meta_path, "garment.yaml") or {}
    except LgnprepError:
        return False
    if not isinstance(meta, dict):
        return False
    params = meta.get("parameters") or {}
    designed = bool(cloth) and cloth.designed(params.get("category"))
    placed = "shape_stratum" if designed else "looseness_stratum"  # where the garment's stratum is recorded
    if meta.get("seed") != item_seed or meta.get("grid_spacing_m") != float(spacing) or params != garment_parameters(
            params.get("category"), params.get("variant"), item_seed, params.get("attempt", 0), spacing, bool(cloth),
            params.get(placed), designed):
        return False
    if (meta.get("cloth") or {}).get("config") != _cloth_meta(cloth):
        return False
    if params.get(placed) != (list(stratum) if stratum else None):
        return False
    try:
        load_garment(folder)
    except LgnprepError:
        return False
    return True


def loaded_digest(path):
    """sha256 of a file (a garment's fabric is seeded by its file, so a re-import gives the same)."""

    return sha256_file(path)[:16]


def parse_body_spec(spec):
    """``anny`` or ``anny:pose=rest,gender=0.3,...`` -> ``(phenotype dict, pose)``."""
    name, _, options = spec.partition(":")
    if name != "anny":
        raise LgnprepError(f"--body {spec!r}: only the anny body is supported (anny[:pose=P,k=v,...])")
    phenotype, pose = {}, "rest"
    for item in filter(None, options.split(",")):
        key, _, value = item.partition("=")
        if key == "pose":
            pose = value
        else:
            try:
                phenotype[key] = float(value)
            except ValueError:
                raise LgnprepError(f"--body {spec!r}: {key}={value!r} is not a number")
    return check_phenotype(phenotype), pose


def import_garment(mesh_path, category, out, sleeve=None, length=None, units=None,
                   body="anny", offset=None, floor=False, expect_loops=None,
                   licence="unknown", source=None, repair=True, place=None, max_faces=MAX_FACES, fit=True,
                   log=None):
    """Clean a real garment mesh, repair it, orient it, place it on the body, bind it to the
    body and write its folder.

    * ``repair`` (:func:`lgnprep.garments.repair.repair_garment`): duplicate faces, non-manifold
      edges and vertices, small pieces, holes; what it changed goes into ``garment.yaml``;
    * orientation: an inside-out garment (winding number about -1 inside) gets its faces flipped;
    * ``place``: ``"auto"`` (:func:`lgnprep.garments.place.place_on_body`; the default without
      ``offset`` or ``floor``) or ``"none"`` (where the file puts it, plus ``offset`` and ``floor``);
    * ``max_faces``: most faces (and vertices) the file may declare, checked on its header
      (:func:`lgnprep.io.mesh.check_mesh_size`);
    * ``fit``: drape it on the body after its placement (:func:`lgnprep.garments.fit.fit_by_cloth`:
      its own shape as the rest shape, let out where it lay inside the body, checked with the
      cloth limits; written with that rest shape as ``pattern.npy``), or keep it as placed.
    """

    log = log or (lambda message: None)
    mesh_path = Path(mesh_path)
    sleeve, length = check_variant(category, sleeve, length, str(mesh_path))
    garment_id = safe_component(mesh_path.stem, mesh_path, "file name (the garment id)")
    check_replaceable(Path(out) / garment_id, "garment.yaml")  # refused before the work, not after it
    loaded = load_mesh(mesh_path, units=units, max_faces=max_faces)
    topology = loaded.topology
    if topology.boundary_loops == 0:
        raise LgnprepError(f"{mesh_path}: a closed mesh has no openings: not a garment (expected an open surface)")
    counts = opening_counts(category, sleeve) if expect_loops is None else (int(expect_loops),)
    if topology.boundary_loops < min(counts) or (topology.boundary_loops not in counts and not repair):
        raise LgnprepError(
            f"{mesh_path}: {topology.boundary_loops} boundary loops, a {category} has {_either(counts)} "
            f"(pass --expect-loops N if this garment is made differently)"
        )
    phenotype, pose = parse_body_spec(body)
    person = make_body(phenotype, pose=pose)
    place = place or ("none" if offset is not None or floor else "auto")
    if place not in ("auto", "none"):
        raise LgnprepError(f"--place {place!r}: expected auto or none")
    shift = np.asarray(offset if offset is not None else (0.0, 0.0, 0.0), dtype=np.float64)
    if floor:
        shift = shift + [0.0, person.vertices[:, 1].min(), 0.0]
    lines = skeleton(person)

    def body_lines(cleaned):
        """The body's lines in the file's frame: where the placement will put the garment."""
        moved = rough_offset(cleaned, category, person) if place == "auto" else shift
        return {part: [line - moved for line in copies] for part, copies in lines.items()}

    vertices, faces = loaded.vertices, loaded.faces
    repair_report = None
    if repair:
        vertices, faces, repair_report = repair_garment(vertices, faces, str(mesh_path), expected_loops=expect_loops,
                                                        skeleton=body_lines, usual_loops=EXPECTED_LOOPS[category])
        changed = {k: v for k, v in repair_report.items() if v and k not in ("pieces", "boundary_loops", "openings")}
        log(f"{mesh_path}: repair: " + (", ".join(f"{k.replace('_', ' ')} {len(v) if isinstance(v, list) else v}"
                                                  for k, v in changed.items()) or "nothing to repair"))
        found = repair_report["openings"]
        if len(found) not in counts:
            names = ", ".join(o["part"] + (f" ({o['span_cm']:.1f} cm across)" if o["part"] == "no part of the body"
                                           else "") for o in found)
            raise LgnprepError(
                f"{mesh_path}: {len(found)} openings ({names}), a {category}"
                + (f" with {sleeve} sleeves" if sleeve else "") + f" has {_either(counts)}"
                + ("; each arm needs its own opening: pass --sleeve none for a strapless or halter top"
                   if category in SLEEVED and sleeve != "none" and len(found) < EXPECTED_LOOPS[category] else "")
                + " (or --expect-loops N if this garment is made differently)")
    inside_out = orientation(vertices, faces, str(mesh_path)) < 0
    if inside_out:
        faces = faces[:, ::-1].copy()
        log(f"{mesh_path}: inside out (winding number about -1 inside it): faces flipped")
    placement = None
    if place == "auto":
        # with the fit, cloth inside the body is the fit's to let out, not a reason to refuse the placement
        vertices, placement = place_on_body(vertices, faces, category, sleeve, person, str(mesh_path),
                                            max_inside=1.0 if fit else None)
        log(f"{mesh_path}: placed on the body: scale {placement['scale']:.3f}, rotation "
            f"{placement['rotation_deg']:.1f} deg, looseness {placement['looseness_m'] * 100:.1f} cm, "
            f"residual {placement['median_residual_m'] * 100:.1f} cm (median)")
    else:
        vertices = vertices + shift
    pattern = cloth_fit = None
    if fit:
        from lgnprep.garments.fit import fit_by_cloth

        vertices, faces, pattern, cloth_fit = fit_by_cloth(vertices, faces, category, person, name=str(mesh_path), log=log)
        stretch = cloth_fit["stretch"]
        remeshed = cloth_fit["remesh"]
        triangles = (f"remeshed from {remeshed['faces_in_file']} faces ({remeshed['why']}) to {remeshed['faces']} at "
                     f"{remeshed['edge_m'] * 100:.1f} cm" if remeshed["remeshed"] else f"its own {remeshed['faces']} faces")
        log(f"{mesh_path}: fitted by the cloth simulator: {triangles}, "
            f"{cloth_fit['before']['inside_fraction'] * 100:.0f}% inside "
            f"the body before ({cloth_fit['let_out_vertices']} vertices let out, rest shape x{cloth_fit['rest_scale']:.3f}), "
            f"stretch median {stretch['median']:.3f}, p95 {stretch['p95']:.3f}, "
            f"{cloth_fit['drape']['simulated_seconds']:.1f} s simulated")
    if repair_report is not None and expect_loops is None:
        _name_openings(repair_report["openings"], vertices, faces, lines)
    bones, weights = transfer_weights(vertices, faces, person)
    final = mesh_topology(faces, len(vertices))
    fabric = garment_fabric(derive_seed(0, f"import-{garment_id}-{loaded_digest(mesh_path)}"))
    meta = {
        "id": garment_id,
        "category": category,
        **({"sleeve": sleeve} if sleeve else {}),
        **({"length": length} if length else {}),
        "units": "m",
        "source": source or str(mesh_path),
        "source_units": loaded.units,
        "licence": licence,
        "body": _body_meta(person),
        "boundary_loops": final.boundary_loops,
        "non_manifold_edges": final.non_manifold_edges,
        "repair": repair_report,
        "orientation": "flipped (the file was inside out)" if inside_out else "as in the file",
        "placement": placement or {"offset_m": [float(v) for v in (offset if offset is not None else (0, 0, 0))],
                                   "floor": bool(floor)},
        "fit": fit_report(vertices, person),
        **({"cloth": cloth_fit} if cloth_fit else {}),
    }
    return save_garment(Path(out) / garment_id, vertices, faces, meta, bones, weights, person.bone_labels,
                        fabric=fabric, pattern=pattern)


def _name_openings(openings, vertices, faces, lines):
    """Name the openings again by the body's lines now that the garment is on the body (the
    repair named them on the rough placement); a name is kept where no line passes now."""
    loops = boundary_loops(vertices, faces)  # longest first, as the repair listed its openings
    for opening, (half_edges, _) in zip(openings, loops):
        opening["part"] = opening_name(loop_parts(vertices, half_edges, lines)) or opening["part"]


def _either(counts):
    return " or ".join(str(n) for n in counts)


def guess_category(vertices, faces, marks):
    """Category and variant of a clothes piece from where it sits on the rest (A-pose) body."""
    top, bottom = vertices[:, 1].max(), vertices[:, 1].min()
    loops = mesh_topology(faces, len(vertices)).boundary_loops
    knee_y = float(marks.knee[:, 1].mean())
    if top > marks.waist_y + 0.12:
        arm = marks.wrist[0] - marks.shoulder[0]
        side = vertices[:, 0] > 0
        reach = ((vertices[side] - marks.shoulder[0]) @ arm / (arm @ arm)).max() if side.any() else 0
        sleeve = "long" if reach > 0.75 else "short" if reach > 0.15 else "none"
        if bottom < knee_y + 0.1:
            return "dress", {"sleeve": sleeve}
        return ("coat" if loops == 3 else "shirt"), {"sleeve": sleeve}
    if loops >= 3:
        return "pant", {"length": "long" if bottom < knee_y - 0.1 else "short"}
    return "skirt", {}


def _checked_mhclo(path):
    """``(path, binding, obj path, obj v lines in metres)`` of one ``.mhclo``, validated: its
    rows, its ``obj_file`` beside it, one row per ``v`` line."""
    if path.suffix != ".mhclo":
        raise LgnprepError(f"{path}: expected a .mhclo file")
    binding = makehuman.parse_mhclo(path)
    obj = confined(path.parent, binding["obj_file"], path, "obj_file")
    if not obj.exists():
        raise LgnprepError(f"{path}: its obj_file {obj.name} is missing beside it")
    lines = makehuman.obj_vertex_lines(obj) * 0.1  # decimetres, as load_mesh scales them
    if len(lines) != len(binding["indices"]):
        raise LgnprepError(f"{path}: {len(binding['indices'])} vertex rows after 'verts' on line "
                           f"{binding['verts_line']}, but {obj.name} has {len(lines)} v lines (one row per v line)")
    return path, binding, obj, lines


def import_makehuman(sources, out, mapping=None, phenotype=None, log=print):
    """Import MakeHuman clothes (``.mhclo`` + ``.obj``) split into pieces, bound to anny."""
    paths = []
    for source in map(Path, sources):
        paths += sorted(source.glob("*.mhclo")) if source.is_dir() else [source]
    if not paths:
        raise LgnprepError(f"{', '.join(map(str, sources))}: no .mhclo files")
    overrides = {}
    if mapping:
        overrides = read_yaml(mapping, "mapping file") or {}
        if not isinstance(overrides, dict):
            raise LgnprepError(f"{mapping}: expected a mapping of clothes names")
    checked = [_checked_mhclo(path) for path in paths]  # every file is validated before any work
    body = make_body(phenotype, pose="rest")
    marks = Landmarks.from_body(body)
    full_dense = dense_weights(body.vertex_bones, body.vertex_weights, len(body.bone_labels))
    folders = []
    for path, binding, obj, lines in checked:
        loaded = load_mesh(obj, units="dm")
        line_of = {tuple(p): i for i, p in enumerate(lines)}
        try:
            row = np.array([line_of[tuple(p)] for p in loaded.vertices], dtype=np.int64)
        except KeyError:
            raise LgnprepError(f"{obj}: a vertex matches no v line (the .obj was re-exported?)")
        fitted = makehuman.fit(binding, body.full_rest_vertices)[row]
        deviation = float(np.linalg.norm(fitted - loaded.vertices, axis=1).mean())
        skin = np.zeros((len(row), len(body.bone_labels)))
        for k in range(3):
            skin += binding["weights"][row, k, None] * full_dense[binding["indices"][row, k]].toarray()
        labels = face_components(loaded.faces)
        for piece in range(labels.max() + 1):
            piece_faces = loaded.faces[labels == piece]
            used = np.unique(piece_faces)
            remap = np.full(len(row), -1, dtype=np.int64)
            remap[used] = np.arange(len(used))
            vertices, faces = fitted[used], remap[piece_faces]
            override = (overrides.get(binding["name"]) or {}).get(piece)
            if override:
                category = override["category"]
                variant = {k: override[k] for k in ("sleeve", "length") if k in override}
            else:
                category, variant = guess_category(vertices, faces, marks)
            check_variant(category, variant.get("sleeve"), variant.get("length"), f"{path}: piece {piece}")
            bones, weights = top_bones(skin[used])
            garment_id = safe_component(f"{binding['name']}_{piece}", path, "name")
            topology = mesh_topology(faces, len(vertices))
            meta = {
                "id": garment_id,
                "category": category,
                **variant,
                "units": "m",
                "source": f"{path.name} + {obj.name} (makehuman-assets), piece {piece}",
                "licence": "CC0-1.0",
                "body": _body_meta(body),
                "boundary_loops": topology.boundary_loops,
                "category_from": "mapping file" if override else "position on the body",
                "fit": {**fit_report(vertices, body), "mean_distance_to_obj_m": deviation},
            }
            mhclo_rows = {
                "indices": binding["indices"][row[used]],
                "weights": binding["weights"][row[used]],
                "offsets": binding["offsets"][row[used]],
                "scale_refs": binding["scale_refs"],
            }
            folders.append(save_garment(Path(out) / garment_id, vertices, faces, meta, bones,
                                        weights, body.bone_labels, mhclo=mhclo_rows,
                                        fabric=garment_fabric(derive_seed(0, f"makehuman-{garment_id}"))))
            log(f"  {garment_id}: {category} {variant or ''} {len(vertices)} vertices, "
                f"{topology.boundary_loops} loops, {meta['fit']['inside_fraction'] * 100:.1f}% inside the body")
    return folders
