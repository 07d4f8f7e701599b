"""The combine summary: counts, rejection reasons, self-intersections, shape change and
penetration before/after per category pair (``combine_summary.json``), and its table."""

import numpy as np

#: Self-intersecting faces of a garment layer at each step: skinned, posed (after untangling),
#: made by the correction (before its untangling), and in the written outfit.
FOLD_STAGES = ("skinned_self_intersecting_faces", "posed_self_intersecting_faces", "folded_by_correction",
               "self_intersecting_faces")
SHAPE_KEYS = ("displacement_mean_m", "displacement_max_m", "stretch_mean", "stretch_max")


def summarise(records):
    """Counts, rejection reasons and penetration before/after per category pair: over all
    outfits (``pairs``) and over those written (``pairs_written``: what the data holds)."""
    pairs = _pair_rows(records)
    reasons = {}
    for record in records:
        if record["status"] != "ok":
            for reason in record["reason"].split("; "):
                kind = ("fold through themselves" if "folds through itself" in reason
                        else "covering check" if reason.startswith("covering check")
                        else "penetration remains" if "after correction" in reason
                        else "cloth limits of the drape")
                reasons[kind] = reasons.get(kind, 0) + 1
    folds = {stage: [0, 0] for stage in FOLD_STAGES}  # [layers, faces]
    shape = {key: [] for key in SHAPE_KEYS}
    for record in records:
        for c in record["correction"][1:]:
            for stage in FOLD_STAGES:
                folds[stage][0] += c[stage] > 0
                folds[stage][1] += c[stage]
            for key in SHAPE_KEYS:
                shape[key].append(c["shape_change"][key])
    written = [c for r in records if r["status"] == "ok" for c in r["correction"][1:]]
    return {
        "outfits": len(records),
        "self_intersections": {stage: {"layers": n, "faces": f} for stage, (n, f) in folds.items()},
        # in the outfits written (the stages above count rejected outfits too)
        "self_intersections_written": {"layers": sum(c["self_intersecting_faces"] > 0 for c in written),
                                       "faces": sum(c["self_intersecting_faces"] for c in written)},
        "shape_change": {key: (float(max(v)) if "max" in key else float(np.mean(v))) if v else None
                         for key, v in shape.items()},
        "written": sum(r["status"] == "ok" for r in records),
        "rejected": sum(r["status"] != "ok" for r in records),
        "rejected_by_reason": reasons,
        "pairs": pairs,
        "pairs_written": _pair_rows([r for r in records if r["status"] == "ok"]),
    }


def _pair_rows(records):
    pairs = {}
    for record in records:
        for p in record["pairs"]:
            key = f"{p['categories'][0]} over {p['categories'][1]}"
            row = pairs.setdefault(key, {"pairs": 0, "before_max_m": 0.0, "after_max_m": 0.0,
                                         "crossings_before": 0, "crossings_after": 0})
            row["pairs"] += 1
            row["before_max_m"] = max(row["before_max_m"], p["before"]["penetration_m"])
            row["after_max_m"] = max(row["after_max_m"], p["after"]["penetration_m"])
            row["crossings_before"] += p["before"]["crossings"]
            row["crossings_after"] += p["after"]["crossings"]
    return pairs


def format_table(summary):
    f = summary["self_intersections"]
    shape = summary["shape_change"]
    lines = [
        f"outfits: {summary['outfits']}, written {summary['written']}, rejected {summary['rejected']}"
        + "".join(f"; {n} {why}" for why, n in summary["rejected_by_reason"].items()),
        "garment layers intersecting themselves (layers/faces): "
        + ", ".join(f"{name} {f[stage]['layers']}/{f[stage]['faces']}" for name, stage in zip(
            ("skinned", "posed (untangled)", "pushed by the correction", "written"), FOLD_STAGES)),
    ]
    if shape["displacement_max_m"] is not None:
        lines.append(f"shape change from the plain skinned copy: displacement mean {shape['displacement_mean_m'] * 1000:.1f} "
                     f"mm, max {shape['displacement_max_m'] * 100:.1f} cm; edge stretch mean "
                     f"{shape['stretch_mean'] * 100:.2f}%, max {shape['stretch_max'] * 100:.0f}%")
    lines.append(f"{'covering pair':<18} {'pairs':>5} {'max before mm':>14} {'max after mm':>13} "
                 f"{'crossings before':>17} {'after':>6}")
    for key, row in sorted(summary["pairs"].items()):
        lines.append(f"{key:<18} {row['pairs']:>5} {row['before_max_m'] * 1000:>14.2f} "
                     f"{row['after_max_m'] * 1000:>13.3f} {row['crossings_before']:>17} {row['crossings_after']:>6}")
    return "\n".join(lines)
