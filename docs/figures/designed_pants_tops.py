"""The figure and table of docs/garments.md's designed pants and tops: on the default anny body in
the making pose, 2 cm edges, a long (slim) and a short (wide) pant (``sample_pant`` seed 1) and a
sleeveless (fitted), a short-sleeved (loose) and a long-sleeved (fitted) top (``sample_top`` seed 1)
and a short-sleeved dress with an A-line skirt (``sample_dress`` seed 1), each sewn, draped (up to ``MAX_SECONDS``
simulated) and checked with the cloth limits; its flat panels with their stitches coloured. Prints
each garment's measures as JSON.

    python docs/figures/designed_pants_tops.py OUT.png
"""

import json
import sys
import time

import numpy as np

from lgnprep.body.anny_body import make_body
from lgnprep.categories import preview_rgb
from lgnprep.garments import drape as drape_module
from lgnprep.garments.cloth import ClothConfig, finish_cloth
from lgnprep.garments.design import Measurements, designed_cut, sample_pant
from lgnprep.garments.design_top import sample_dress, sample_top
from lgnprep.garments.drape import DrapeSettings
from lgnprep.garments.engine import at_rest
from lgnprep.garments.pattern import flat_rim_turning_deg, rim_turning_deg, stretch_summary
from lgnprep.garments.show import GARMENT_RGB, draw_stitches, flat_panels, stitches
from lgnprep.garments.synth import MAKING_POSE, Landmarks
from lgnprep.viz.meshes import contact_sheet

SEED, EDGE, MAX_SECONDS = 1, 0.02, 3.0
#: (category, variant, style draw, stratum: which fit, as a library's garments take them in turn)
GARMENTS = (("pant", "long", sample_pant, (0, 3)), ("pant", "short", sample_pant, (2, 3)),
            ("shirt", "none", sample_top, (0, 2)), ("shirt", "short", sample_top, (1, 2)),
            ("shirt", "long", sample_top, (0, 2)), ("dress", "short", sample_dress, (1, 3)))


def main(out):
    body = make_body(pose=MAKING_POSE)
    measure = Measurements(body)
    marks = Landmarks.from_body(body)
    cloth = ClothConfig(edge=EDGE, patterns="designed", drape=DrapeSettings(max_seconds=MAX_SECONDS))
    skin = (body.vertices, body.faces, preview_rgb("body"))
    items, panels = [], []
    for category, variant, sample, stratum in GARMENTS:
        params = sample(np.random.default_rng(SEED), variant, stratum=stratum)
        name = f"{category} {variant}, {params['fit']}" + (f", {params['skirt']['shape']}" if "skirt" in params else "")
        cut = designed_cut(body, measure, category, params, EDGE, category)
        start = time.perf_counter()
        draped, report = drape_module.drape(*cut.drape_item(body), cloth.drape)
        wall = time.perf_counter() - start
        vertices, faces, pattern, _, checked = finish_cloth(
            cut, draped, report, at_rest(cut.scene(draped, body), cloth.drape), body, cloth, category)
        flat, rims = flat_rim_turning_deg(pattern), rim_turning_deg(vertices, faces)
        design = cut.sewing["design"]
        ends = {"hem_above_ankle_cm": 100 * (float(vertices[:, 1].min()) - float(marks.ankle[:, 1].mean()))}
        if category == "shirt" and variant == "long":
            ends = {"cuff_to_wrist_cm": 100 * min(float(np.linalg.norm(vertices - w, axis=1).min()) for w in marks.wrist)}
        print(json.dumps({"garment": name, "panels": len(cut.sewing["panels"]), "stitches": len(cut.sewing["stitches"]),
                          "faces": len(faces), "simulated_s": report["simulated_seconds"], "wall_s": round(wall, 1),
                          "start_p95": stretch_summary(cut.vertices, faces, pattern)["p95"],
                          "stretch": checked["stretch"], "inside_before_set_off": checked["inside_before_set_off"],
                          "moved_median_cm": 100 * float(np.median(np.linalg.norm(vertices - cut.vertices, axis=1))),
                          **ends, "flat_rim_median_p95_over30": [float(np.median(flat)), float(np.percentile(flat, 95)),
                                                                 int((flat > 30).sum())],
                          "rim_median_p95": [float(np.median(rims)), float(np.percentile(rims, 95))],
                          "design": {k: design[k] for k in ("fit", "variant") if k in design}}), flush=True)
        items.append((f"{name}\nsewn round the body", [skin, (cut.vertices, faces, (0.55, 0.65, 0.95))]))
        items.append((f"{name}\ndraped", [skin, (vertices, faces, GARMENT_RGB)]))
        views = draw_stitches(flat_panels(pattern, GARMENT_RGB), stitches(faces, pattern), 0.02)
        panels.append((f"{name}: {len(cut.sewing['panels'])} panels,\n{len(cut.sewing['stitches'])} stitches coloured",
                       views))
    contact_sheet(out, items + panels, columns=6, views=("front",))


if __name__ == "__main__":
    main(*sys.argv[1:])
