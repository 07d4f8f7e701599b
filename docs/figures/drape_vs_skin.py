"""The figure of docs/outfits.md: outfits of the demo posed by skinning (``--posing skin``) and
draped in their pose (``--posing drape``), front and side, beside DiffAvatar's T-shirt
(../shared/realdata, cm, scaled to metres) at the same scale.

    python docs/figures/drape_vs_skin.py SKIN_OUTFITS DRAPE_OUTFITS OUT.png o0007_rest o0002_rest ...
"""

import sys
from pathlib import Path

import numpy as np
import trimesh

from lgnprep.categories import preview_rgb
from lgnprep.viz.meshes import contact_sheet

SKIN = (0.55, 0.38, 0.28)


def outfit_meshes(folder):
    meshes = []
    for path in sorted(Path(folder).glob("layer_*_*.ply")):
        mesh = trimesh.load(path, process=False)
        category = path.stem.split("_", 2)[2]
        colour = SKIN if category == "body" else preview_rgb(category)
        meshes.append((np.asarray(mesh.vertices), np.asarray(mesh.faces), colour))
    return meshes


def main(skin, drape, out, *outfits):
    items = []
    for name in outfits:
        items.append((f"{name} skin", outfit_meshes(Path(skin) / name)))
        items.append((f"{name} drape", outfit_meshes(Path(drape) / name)))
    realdata = Path(__file__).resolve().parents[3] / "shared" / "realdata" / "da_tshirt.obj"
    if realdata.exists():
        shirt = trimesh.load(realdata, process=False, force="mesh")
        vertices = np.asarray(shirt.vertices) / 100.0
        vertices -= vertices.mean(axis=0)
        items.append(("DiffAvatar T-shirt", [(vertices, np.asarray(shirt.faces), preview_rgb("shirt"))]))
    contact_sheet(out, items, views=("front", "side"), panel=4.0)


if __name__ == "__main__":
    main(*sys.argv[1:])
