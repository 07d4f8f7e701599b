"""Where a library's long sleeves, long pant legs and waists end, against the joints of the body
each garment was made on (its ``garment.yaml``), in the making pose (issue 40: names tell the
truth). A cuff or hem is its opening's centre: a cuff's distance short of the wrist along the
forearm, a hem's height above the ankle, a waist's height against the natural waist (spine03).

    .venv/bin/python bench/garment_lengths.py LIBRARY
"""

import sys
from pathlib import Path

import numpy as np


def main(library):
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.library import list_library, load_garment
    from lgnprep.garments.repair import boundary_loops
    from lgnprep.garments.synth import MAKING_POSE, Landmarks

    marks_of = {}
    for folder in list_library(Path(library)):
        garment = load_garment(folder)
        phenotype = (garment.meta.get("body") or {}).get("phenotype") or {}
        key = tuple(sorted(phenotype.items()))
        if key not in marks_of:
            marks_of[key] = Landmarks.from_body(make_body(dict(phenotype), pose=MAKING_POSE))
        marks = marks_of[key]
        centres = [garment.vertices[np.unique(half.ravel())].mean(axis=0)
                   for half, _ in boundary_loops(garment.vertices, garment.faces)]
        name, line = folder.name, []
        if "long" in name and not name.startswith("pant"):
            for k in range(2):
                axis = (marks.wrist[k] - marks.elbow[k]) / np.linalg.norm(marks.wrist[k] - marks.elbow[k])
                centre = min(centres, key=lambda c: np.linalg.norm(c - marks.wrist[k]))
                line.append(f"cuff {k} {(marks.wrist[k] - centre) @ axis * 100:4.1f} cm short of the wrist")
        if name.startswith("pant") and "long" in name:
            for k in range(2):
                centre = min(centres, key=lambda c: np.linalg.norm(c - marks.ankle[k]))
                line.append(f"hem {k} {(centre[1] - marks.ankle[k][1]) * 100:4.1f} cm above the ankle")
        if name.startswith(("pant", "skirt")):
            line.append(f"waist {(max(c[1] for c in centres) - marks.waist_y) * 100:+4.1f} cm from the natural waist")
        if line:
            print(f"{name:16s} " + "; ".join(line))


if __name__ == "__main__":
    main(*sys.argv[1:])
