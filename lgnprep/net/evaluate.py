"""``lgn eval PRED_DIR GT_OUTFIT``: P2S and Chamfer per layer, penetration between predicted layers.

Predicted layers (``layer_<k>_<category>.ply`` from ``lgn infer``) are matched to the ground-truth
outfit's layers by category. P2S: mean distance from points sampled on the prediction to the
ground-truth surface; Chamfer: the mean of that and the reverse (both in cm, 10,000 area-uniform
samples, seeded). Penetration: :func:`lgnprep.geometry.contact.penetration` between predicted
layers for each covering pair of the ground truth whose layers were predicted (cm).
"""

import json
from pathlib import Path

import igl
import numpy as np
import trimesh

from lgnprep.errors import LgnprepError
from lgnprep.io.safety import quote, read_text
from lgnprep.geometry.sampling import area_sample
from lgnprep.geometry.contact import Surface, penetration
from lgnprep.outfits.folder import categories as outfit_categories
from lgnprep.outfits.folder import load_outfit
from lgnprep.names import PREDICTION


def _distance(points, vertices, faces):
    squared, _, _ = igl.point_mesh_squared_distance(points, vertices, faces)
    return np.sqrt(np.asarray(squared))


def check_prediction(pred_dir, meta, predicted):
    """Refuse a prediction of another outfit than the ground truth ``meta``: the outfit its
    ``prediction.json`` names (``lgn infer --view``), or predicted garment categories the outfit
    lacks (they would match nothing, and the body alone be scored)."""
    record = Path(pred_dir) / PREDICTION
    if record.exists():
        try:
            recorded = json.loads(read_text(record, "prediction record"))
        except ValueError as error:
            raise LgnprepError(f"{record}: not valid JSON ({str(error)[:120]})") from None
        outfit = recorded.get("outfit") if isinstance(recorded, dict) else None
        if outfit is not None and outfit != meta["id"]:
            raise LgnprepError(f"{pred_dir}: a prediction of outfit {quote(outfit)} ({record}), the ground truth is "
                               f"outfit {quote(meta['id'])}: pass that outfit's folder")
    categories = outfit_categories(meta)
    foreign = [c for c in predicted if c not in categories]
    if foreign:
        raise LgnprepError(f"{pred_dir}: predicted layers {', '.join(foreign)} are not in the ground-truth outfit "
                           f"{quote(meta['id'])} (layers {', '.join(categories)}): a prediction of another outfit?")


def evaluate(pred_dir, gt_outfit, samples=10000, seed=0):
    """``{"outfit", "layers": [{layer, p2s_cm, chamfer_cm}], "penetration": [...]}``; a
    prediction of another outfit is refused (:func:`check_prediction`)."""
    meta, gt_layers = load_outfit(gt_outfit)
    predicted = {}
    for path in sorted(Path(pred_dir).glob("layer_*_*.ply")):
        category = path.stem.split("_", 2)[2]
        mesh = trimesh.load(path, process=False, force="mesh")
        predicted[category] = (np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64))
    if not predicted:
        raise LgnprepError(f"{pred_dir}: no predicted layers (layer_<k>_<category>.ply)")
    check_prediction(pred_dir, meta, predicted)
    rng = np.random.default_rng(seed)
    rows = []
    for layer in gt_layers:
        if layer.category not in predicted:
            continue
        pv, pf = predicted[layer.category]
        p_points, _ = area_sample(pv, pf, samples, rng)
        g_points, _ = area_sample(layer.vertices, layer.faces, samples, rng)
        p2s = _distance(p_points, layer.vertices, layer.faces).mean() * 100
        reverse = _distance(g_points, pv, pf).mean() * 100
        rows.append({"layer": layer.category, "p2s_cm": float(p2s), "chamfer_cm": float((p2s + reverse) / 2)})
    categories = outfit_categories(meta)
    pairs = []
    for j, i in meta["covers"]:
        outer, inner = categories[j], categories[i]
        if outer in predicted and inner in predicted:
            report = penetration(Surface(*predicted[outer], closed=False),
                                 Surface(*predicted[inner], closed=(i == 0)))
            pairs.append({"pair": [outer, inner], "penetration_cm": report.penetration_m * 100,
                          "crossings": report.crossings})
    return {"outfit": meta["id"], "layers": rows, "penetration": pairs}


def over_seeds(results):
    """The evaluations of one outfit by runs trained with different seeds (``{seed: evaluate()
    result}``) as one: per layer the mean P2S and Chamfer, their spread (max - min) and each
    run's value (in the order of ``seeds``; a run that predicted no surface for a layer is listed
    in ``missing_seeds`` and left out of its figures); per covering pair the mean and the largest
    penetration and the most crossings. One seed gives its own figures and spreads of 0."""
    seeds = list(results)
    outfits = {r["outfit"] for r in results.values()}
    if len(outfits) != 1:
        raise LgnprepError(f"evaluations of different outfits cannot be pooled: {', '.join(sorted(outfits))}")
    layers = []
    names = list(dict.fromkeys(row["layer"] for s in seeds for row in results[s]["layers"]))
    for name in names:
        found = {s: next((r for r in results[s]["layers"] if r["layer"] == name), None) for s in seeds}
        rows = [row for row in found.values() if row is not None]
        # a run that predicted no surface for the layer has no figure for it: named, not averaged in
        entry = {"layer": name, "missing_seeds": [s for s, row in found.items() if row is None]}
        for key in ("p2s_cm", "chamfer_cm"):
            values = [row[key] for row in rows]
            entry.update({key: float(np.mean(values)), f"{key}_spread": float(np.ptp(values)),
                          f"{key}_per_seed": [float(v) for v in values]})
        layers.append(entry)
    pairs = []
    for pair in list({tuple(p["pair"]): p for s in seeds for p in results[s]["penetration"]}.values()):
        rows = [next((p for p in results[s]["penetration"] if p["pair"] == pair["pair"]), None) for s in seeds]
        rows = [row for row in rows if row is not None]
        pairs.append({"pair": pair["pair"], "penetration_cm": float(np.mean([r["penetration_cm"] for r in rows])),
                      "penetration_cm_max": float(max(r["penetration_cm"] for r in rows)),
                      "crossings": int(max(r["crossings"] for r in rows))})
    return {"outfit": outfits.pop(), "seeds": seeds, "layers": layers, "penetration": pairs}


def format_report(report):
    """The evaluation as a table; pooled over several seeds (:func:`over_seeds`), each figure is
    the mean with its spread (max - min) beside it."""
    seeds = report.get("seeds", [None])
    if len(seeds) < 2:
        lines = [f"{'layer':<8} {'P2S cm':>8} {'Chamfer cm':>11}"]
        lines += [f"{r['layer']:<8} {r['p2s_cm']:>8.3f} {r['chamfer_cm']:>11.3f}" for r in report["layers"]]
    else:
        lines = [f"mean over {len(seeds)} training seeds ({', '.join(map(str, seeds))}), spread = max - min",
                 f"{'layer':<8} {'P2S cm':>8} {'spread':>7} {'Chamfer cm':>11} {'spread':>7}"]
        lines += [f"{r['layer']:<8} {r['p2s_cm']:>8.3f} {r['p2s_cm_spread']:>7.3f} {r['chamfer_cm']:>11.3f} "
                  f"{r['chamfer_cm_spread']:>7.3f}"
                  + (f"  (no surface from seed {', '.join(map(str, r['missing_seeds']))})" if r["missing_seeds"] else "")
                  for r in report["layers"]]
    lines += [f"max penetration {p['pair'][0]} over {p['pair'][1]}: {p['penetration_cm']:.3f} cm "
              f"({p['crossings']} crossing edges)" for p in report["penetration"]]
    return "\n".join(lines)
