"""A cloth library and its outfits in figures: per garment the rest-pose gap, stretch, penetration,
self-intersections and drape (the table of docs/garments.md); per combine output the outfits
written, crossings and penetration left, the correction's displacement and every hair's bound.

    .venv/bin/python bench/library_report.py LIB [OUTFITS]

(docs/garments.md: LIB = `lgnprep garments synth --seed 3 --out LIB --workers 2`, OUTFITS =
`lgnprep combine LIB --poses 7 --out OUTFITS`.)
"""

import json
import statistics
import sys
from pathlib import Path

import numpy as np


def garment_rows(library):
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.library import list_library, load_garment
    from lgnprep.geometry import signed_distance
    from lgnprep.outfits.posing import BodyCache, dress_garment

    bodies, body = BodyCache(), make_body(None, "rest")
    print("| garment | gap (rest pose, cm) | stretch median | p05 | p95 | penetration (m) | self-intersecting faces "
          "| settled share | simulated s | drape s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for folder in list_library(library):
        garment = load_garment(folder)
        gap = float(np.median(signed_distance(body.vertices, body.faces,
                                              dress_garment(garment, None, "rest", bodies))))
        cloth = garment.meta.get("cloth") or {}
        stretch, drape = cloth.get("stretch") or {}, cloth.get("drape") or {}
        print(f"| {garment.id} | {gap * 100:.2f} | {stretch.get('median', 0):.3f} | {stretch.get('p05', 0):.3f} "
              f"| {stretch.get('p95', 0):.3f} | {cloth.get('penetration_m')} | {cloth.get('self_intersecting_faces')} "
              f"| {drape.get('settled_fraction', 0):.3f} | {drape.get('simulated_seconds', 0):.2f} "
              f"| {drape.get('wall_seconds', 0):.0f} |")


def outfit_summary(outfits):
    import trimesh

    from lgnprep.appearance.hair import hair_bound
    from lgnprep.geometry import signed_distance

    records = [json.loads(p.read_text()) for p in sorted(Path(outfits).glob("o*/combine_record.json"))]
    written = [r for r in records if r["status"] == "ok"]
    crossings = sum(p["after"]["crossings"] for r in written for p in r["pairs"])
    penetration = max((p["after"]["penetration_m"] for r in written for p in r["pairs"]), default=0.0)
    largest = [r["displacement"]["max_m"] for r in written]
    gradient = [r["displacement"]["gradient_max"] for r in written]
    summary = json.loads((Path(outfits) / "combine_summary.json").read_text())
    print(f"{len(written)} of {summary['outfits']} outfits written; crossings after correction {crossings}, "
          f"penetration {penetration * 100:.3f} cm; displacement median {statistics.median(largest) * 100:.1f} "
          f"cm, max {max(largest) * 100:.1f} cm; gradient median {statistics.median(gradient):.2f}, "
          f"max {max(gradient):.2f}")
    by_kind = {}
    for r in written:
        by_kind.setdefault(r["combination"], []).append(r["displacement"]["max_m"])
    for kind, values in sorted(by_kind.items()):
        print(f"  {kind}: {len(values)} outfits, largest displacement "
              f"{min(values) * 100:.1f}-{max(values) * 100:.1f} cm")
    worst = 0.0
    for r in written:
        folder = Path(outfits) / r["id"]
        style = json.loads((folder / "outfit.json").read_text())["appearance"]["hair"]["style"]
        hair, body = (trimesh.load(folder / name, process=False) for name in ("hair.ply", "layer_00_body.ply"))
        distance = signed_distance(np.asarray(body.vertices), np.asarray(body.faces), np.asarray(hair.vertices))
        worst = max(worst, distance.max() / hair_bound(style))
    print(f"hair: the largest distance over its bound {worst:.2f} (within it: <= 1)")


if __name__ == "__main__":
    garment_rows(sys.argv[1])
    if len(sys.argv) > 2:
        outfit_summary(sys.argv[2])
