"""``lgnprep export --format lgn OUTFITS SHARDS --out DIR``: the layout the official LGN code reads.

```
DIR/RENDERS/<combination>/<pose>_<pant>_<shirt>_<coat>_<skirt>_<dress>.png        view 0 (front)
DIR/RENDERS/<combination>/<pose>_<pant>_<shirt>_<coat>_<skirt>_<dress>.pgn.png    its segmentation
DIR/RENDERS/<combination>/<pose>_<...>_<category>_ind.png                          indicator mask per garment
DIR/RENDERS/<combination>/<pose>_<...>_v<k>.png (.pgn.png, _<category>_ind.png)    the other views
DIR/GEO/<combination>/<pose>_<...>/<category>.pkl                                  per layer (body too)
```
Each garment slot of the name holds the garment's library id with ``_`` written ``-`` (the name
is split at ``_``; so is the pose name), or ``0`` when the outfit has no garment of that category. Segmentation PNGs use the official colours, which the official code
gives in BGR (OpenCV): shirt [0,65,145], pant [65,0,65], coat [65,145,0], skirt [65,0,145],
dress [145,65,65]; the files hold them so that ``cv2.imread`` returns exactly those; the body is
(BGR) [150,180,220] for skin and [190,220,255] for the face (our choice).

Pickle keys (float32 arrays, metres): ``surface_pts (S, 3)`` and ``nmls (S, 3)`` — points on the
layer's surface and their normals; ``P (N, 3)`` and ``sdf (N,)`` — the SDF samples and this
layer's SDF; ``ind_surface_pts (M, 3)`` and ``ind_nmls (M, 3)`` — points on the GIF's 0.5 level
set and its normals; ``ind_P (G, 3)`` and ``ind_sdf (G,)`` — the GIF samples and the signed
distance to that level set, negative where the GIF is 1 (the official GIF target is
``ind_sdf < 0``); ``ind_edges (E, 2, 3)`` — the garment's boundary edges. The body's pickle has
no ``ind_*`` keys (its GIF is 1 everywhere).
"""

import json
import pickle
from pathlib import Path

import igl
import numpy as np

from lgnprep.categories import LGN_NAME_SLOTS as NAME_SLOTS
from lgnprep.config import SampleFieldsConfig
from lgnprep.errors import LgnprepError
from lgnprep.geometry.garment import GarmentField
from lgnprep.geometry.sampling import area_sample
from lgnprep.geometry.topology import boundary_edges
from lgnprep.io.atomic import atomic_path, write_png
from lgnprep.io.shards import index_shards, read_outfit
from lgnprep.outfits.folder import load_outfit
from lgnprep.render.stage import label_image, read_views


def _stem(meta):
    by_category = {layer["category"]: str(layer.get("name", layer["category"])).replace("_", "-")
                   for layer in meta["layers"][1:]}
    return "_".join([meta["pose"].replace("_", "-")] + [str(by_category.get(c, 0)) for c in NAME_SLOTS])


def _layer_pickle(fields, layer, garment, config, rng):
    rows = fields["surface/layer"] == layer
    data = {
        "surface_pts": fields["surface/points"][rows],
        "nmls": fields["surface/normals"][rows],
        "P": fields["sdf/points"],
        "sdf": fields["sdf/values"][:, layer],
    }
    if garment is None:
        return data
    field = GarmentField(garment.vertices, garment.faces, w_h=config.w_h, delta=config.delta)
    level_v, level_f = field.gif_level_set(config.gif_padding, config.gif_resolution)
    count = int((fields["gif/source_layer"] == layer).sum()) or 1024
    points, normals = area_sample(level_v, level_f, count, rng)
    ind_p = fields["gif/points"].astype(np.float64)
    squared, _, _ = igl.point_mesh_squared_distance(ind_p, level_v, level_f)
    inside = fields["gif/values"][:, layer] == 1
    edges = boundary_edges(garment.faces)
    data.update({
        "ind_surface_pts": points.astype(np.float32),
        "ind_nmls": normals.astype(np.float32),
        "ind_P": fields["gif/points"],
        "ind_sdf": np.where(inside, -1.0, 1.0).astype(np.float32) * np.sqrt(squared).astype(np.float32),
        "ind_edges": garment.vertices[edges].astype(np.float32),
    })
    return data


def export_lgn(outfits, shards, out, log=print):
    """Export every outfit that has a field shard and a view shard; returns the count."""
    index = index_shards(shards)
    config_path = Path(shards) / "fields_config.json"
    config = SampleFieldsConfig.from_dict(json.loads(config_path.read_text())["config"] if config_path.exists()
                                          else {}, str(config_path))
    out = Path(out)
    count = 0
    for outfit_id, (fields_path, views_path, _) in index.items():
        folder = Path(outfits) / outfit_id
        if not folder.exists():
            raise LgnprepError(f"{folder}: outfit {outfit_id} of {fields_path} is not in {outfits}")
        meta, layers = load_outfit(folder)
        combination = meta.get("combination", "outfit")
        stem = _stem(meta)
        renders = out / "RENDERS" / combination
        renders.mkdir(parents=True, exist_ok=True)
        views = read_views(views_path, outfit_id)
        for v in range(len(views["rgb"])):
            name = stem if v == 0 else f"{stem}_v{v}"
            write_png(renders / f"{name}.png", views["rgb"][v])
            write_png(renders / f"{name}.pgn.png", label_image(views["segmentation"][v]))
            for k, layer in enumerate(layers[1:], start=1):
                mask = views["mask_indicator"][v, k].astype(np.uint8) * 255
                write_png(renders / f"{name}_{layer.category}_ind.png", mask)
        fields = read_outfit(fields_path, outfit_id)
        geo = out / "GEO" / combination / stem
        geo.mkdir(parents=True, exist_ok=True)
        rng = np.random.default_rng(fields["seed"])
        for k, layer in enumerate(layers):
            data = _layer_pickle(fields, k, layer if k else None, config, rng)
            with atomic_path(geo / f"{layer.category}.pkl") as tmp, open(tmp, "wb") as handle:
                pickle.dump(data, handle, protocol=4)
        count += 1
        log(f"  {outfit_id} -> RENDERS/{combination}/{stem}.png, GEO/{combination}/{stem}/")
    return count
