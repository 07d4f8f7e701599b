"""The figure and table of docs/garments.md's designed patterns: the three skirt shapes of
``sample_skirt`` seed 1 on the default anny body in the making pose, 2 cm edges, each sewn,
draped (up to ``MAX_SECONDS`` simulated: the circle needs about 4) and checked with the cloth
limits; its flat panels with their stitches coloured. Prints each skirt's measures as JSON.

    python docs/figures/designed_skirts.py OUT.png
"""

import json
import sys
import time

import numpy as np

from lgnprep.body.anny_body import make_body
from lgnprep.categories import preview_rgb
from lgnprep.garments import drape as drape_module
from lgnprep.garments.cloth import ClothConfig, finish_cloth
from lgnprep.garments.design import SKIRT_SHAPES, Measurements, designed_cut, sample_skirt
from lgnprep.garments.drape import DrapeSettings
from lgnprep.garments.engine import at_rest
from lgnprep.garments.pattern import flat_rim_turning_deg, rim_turning_deg, stretch_summary
from lgnprep.garments.show import GARMENT_RGB, draw_stitches, flat_panels, stitches
from lgnprep.garments.synth import MAKING_POSE
from lgnprep.viz.meshes import contact_sheet

SEED, EDGE, MAX_SECONDS = 1, 0.02, 6.0


def main(out):
    body = make_body(pose=MAKING_POSE)
    measure = Measurements(body)
    cloth = ClothConfig(edge=EDGE, patterns="designed", drape=DrapeSettings(max_seconds=MAX_SECONDS))
    skin = (body.vertices, body.faces, preview_rgb("body"))
    items, panels = [], []
    for shape in SKIRT_SHAPES:
        cut = designed_cut(body, measure, "skirt", sample_skirt(np.random.default_rng(SEED), shape), EDGE, "skirt")
        start = time.perf_counter()
        draped, report = drape_module.drape(*cut.drape_item(body), cloth.drape)
        wall = time.perf_counter() - start
        vertices, faces, pattern, _, checked = finish_cloth(
            cut, draped, report, at_rest(cut.scene(draped, body), cloth.drape), body, cloth, "skirt")
        flat, rims = flat_rim_turning_deg(pattern), rim_turning_deg(vertices, faces)
        print(json.dumps({"shape": shape, "faces": len(faces), "simulated_s": report["simulated_seconds"], "wall_s": wall,
                          "start_p95": stretch_summary(cut.vertices, faces, pattern)["p95"],
                          "stretch": checked["stretch"], "hem_y": float(vertices[:, 1].min()),
                          "design_hem_y": cut.sewing["design"]["hem_y"],
                          "flat_rim_median_p95_over30": [float(np.median(flat)), float(np.percentile(flat, 95)),
                                                         int((flat > 30).sum())],
                          "rim_median_p95": [float(np.median(rims)), float(np.percentile(rims, 95))]}), flush=True)
        items.append((f"{shape}: sewn round the body", [skin, (cut.vertices, faces, (0.55, 0.65, 0.95))]))
        items.append((f"{shape}: draped", [skin, (vertices, faces, GARMENT_RGB)]))
        views = draw_stitches(flat_panels(pattern, GARMENT_RGB), stitches(faces, pattern), 0.02)
        panels.append((f"{shape}: its two panels, stitches coloured\n(red: front.right = back.left,\n"
                       "yellow: front.left = back.right)", views))
    contact_sheet(out, items + panels, columns=6)


if __name__ == "__main__":
    main(*sys.argv[1:])
