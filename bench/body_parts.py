"""Where a predicted body misses: the body's reconstruction error per part (head, torso, arms,
legs), the parts read from the ground-truth body's own skinning (each vertex's strongest anny
bone: upperarm/lowerarm/wrist/fingers/metacarpals are the arms, upperleg/lowerleg/foot/toes the
legs, neck/head/eyes the head, the rest the torso).

Printed per part: its share of the ground-truth surface area; the mean distance from the ground
truth to the prediction (what is missing shows here) and that part's share of the sum; the mean
distance from the prediction to the ground truth and the share of predicted points there.

    .venv/bin/python bench/body_parts.py PRED OUTFIT

``PRED``: a folder of predicted layers (``lgn infer``, ``lgnprep run``'s ``pred/``); ``OUTFIT``:
the ground-truth outfit folder.
"""

import argparse
import json
from pathlib import Path

import igl
import numpy as np
import trimesh

PARTS = {"arms": ("upperarm", "lowerarm", "wrist", "finger", "metacarpal"),
         "legs": ("upperleg", "lowerleg", "foot", "toe"), "head": ("neck", "head", "eye")}


def body_parts(outfit):
    """``(vertices, faces, part name per vertex)`` of the outfit's ground-truth body."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.outfits.folder import load_outfit

    meta, layers = load_outfit(outfit)
    body = make_body(meta["body"]["phenotype"], meta["pose"])
    if not np.allclose(body.vertices, layers[0].vertices, atol=1e-6):
        raise SystemExit(f"{outfit}: its body layer is not anny's body for its phenotype and pose")
    rows = body.body_vertex_index
    strongest = body.vertex_bones[rows, np.argmax(body.vertex_weights[rows], axis=1)]
    names = np.array([body.bone_labels[b].split(".")[0] for b in strongest])
    part = np.full(len(names), "torso", dtype=object)
    for name, prefixes in PARTS.items():
        part[np.array([n.startswith(prefixes) for n in names])] = name
    return layers[0].vertices, layers[0].faces, part


def part_errors(pred, outfit, samples=20000):
    """Per part of the ground-truth body of ``outfit``: its area share, the mean distance (cm) from
    the ground truth to the predicted body of ``pred`` and its share of the sum, the mean
    distance from the prediction to the ground truth and the share of predicted points there;
    ``"all"``: the means over the whole body."""
    from lgnprep.geometry.sampling import area_sample

    gv, gf, part = body_parts(outfit)
    mesh = trimesh.load(Path(pred) / "layer_00_body.ply", process=False, force="mesh")
    pv, pf = np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64)
    rng = np.random.default_rng(0)
    g, _ = area_sample(gv, gf, samples, rng)
    p, _ = area_sample(pv, pf, samples, rng)
    g_part = part[gf[igl.point_mesh_squared_distance(g, gv, gf)[1], 0]]
    to_pred = np.sqrt(igl.point_mesh_squared_distance(g, pv, pf)[0]) * 100
    squared, face, _ = igl.point_mesh_squared_distance(p, gv, gf)
    to_gt, p_part = np.sqrt(squared) * 100, part[gf[face, 0]]
    result = {"all": {"gt_to_pred_cm": float(to_pred.mean()), "pred_to_gt_cm": float(to_gt.mean())}}
    for name in ("head", "torso", "arms", "legs"):
        here, there = g_part == name, p_part == name
        result[name] = {"area_share": float(here.mean()), "gt_to_pred_cm": float(to_pred[here].mean()),
                        "share_of_gt_to_pred": float(to_pred[here].sum() / to_pred.sum()),
                        "pred_to_gt_cm": float(to_gt[there].mean()) if there.any() else None,
                        "pred_points_share": float(there.mean())}
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("pred", type=Path)
    parser.add_argument("outfit", type=Path)
    parser.add_argument("--samples", type=int, default=20000)
    args = parser.parse_args()
    result = part_errors(args.pred, args.outfit, args.samples)
    print(f"{args.pred} against {args.outfit}: ground truth -> prediction {result['all']['gt_to_pred_cm']:.2f} cm, "
          f"prediction -> ground truth {result['all']['pred_to_gt_cm']:.2f} cm (means)")
    print(f"{'part':>6} {'area':>6} {'gt->pred cm':>12} {'share':>6} {'pred->gt cm':>12} {'pred pts':>9}")
    for name in ("head", "torso", "arms", "legs"):
        row = result[name]
        shown = f"{row['pred_to_gt_cm']:12.2f}" if row["pred_to_gt_cm"] is not None else f"{'-':>12}"
        print(f"{name:>6} {row['area_share']:6.2f} {row['gt_to_pred_cm']:12.2f} {row['share_of_gt_to_pred']:6.2f} "
              f"{shown} {row['pred_points_share']:9.2f}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
