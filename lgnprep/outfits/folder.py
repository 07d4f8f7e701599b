"""The outfit folder, written by ``lgnprep combine`` and read by every later stage.

```
OUTFITS/<outfit_id>/
  outfit.json                 id, combination, layers (category, name, mesh, source, ...), covers,
                              pose, body, seeds, clearance, measured penetration (docs/outfits.md)
  layer_<k>_<category>.ply    one mesh per layer, k = 0 the body; metres, float64
  layer_<k>_<category>_uv.npy garments: (F, 3, 2) float32 texture coordinates (metres) per face corner
  hair.ply                    the hair (drawn with the body; not a layer: no fields)
  preview.png                 front and side view (optional)
  combine_record.json         the correction record (combine's resume marker)
```
This module is the one reader and writer of that layout.
"""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lgnprep.categories import BODY
from lgnprep.errors import LgnprepError
from lgnprep.io.atomic import list_folders
from lgnprep.io.mesh import write_ply

META = "outfit.json"
REQUIRED = ("id", "layers", "covers", "pose")


@dataclass
class Layer:
    """One layer of an outfit: ``vertices (V, 3) float64``, ``faces (F, 3) int64``."""

    name: str
    category: str
    vertices: np.ndarray
    faces: np.ndarray


def mesh_name(index, category):
    """File name of layer ``index``'s mesh."""
    return f"layer_{index:02d}_{category}.ply"


def uv_name(index, category):
    """File name of layer ``index``'s texture coordinates."""
    return f"layer_{index:02d}_{category}_uv.npy"


HAIR = "hair.ply"


def _read_mesh(path, folder):
    """``(vertices (V, 3) float64, faces (F, 3) int64)`` of a mesh an outfit lists, or an error
    naming the file and what is wrong with it."""
    import trimesh

    if not path.exists():
        raise LgnprepError(f"{path}: missing (listed in {folder / META})")
    try:
        mesh = trimesh.load(path, process=False, force="mesh")
    except Exception as error:  # noqa: BLE001 - trimesh's readers fail in many ways; name the file
        raise LgnprepError(f"{path}: cannot be read as a mesh ({type(error).__name__}: {error}); "
                           "it may be truncated: run lgnprep combine again") from error
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    if len(getattr(mesh, "faces", ())) == 0:
        raise LgnprepError(f"{path}: empty mesh")
    if not np.isfinite(vertices).all():
        raise LgnprepError(f"{path}: NaN or infinite vertex coordinates")
    return vertices, np.asarray(mesh.faces, dtype=np.int64)


def load_appearance(folder, meta):
    """What an outfit looks like: ``{"skin_rgb", "lights", "hair": {"style", "rgb", "vertices",
    "faces"} or None, "fabrics": [per layer fabric or None], "uv": [per layer (F, 3, 2) or None]}``;
    None for an outfit written without one (analytic test outfits)."""
    folder = Path(folder)
    appearance = meta.get("appearance")
    if not appearance:
        return None
    uv = [np.load(folder / entry["uv"]) if entry.get("uv") else None for entry in meta["layers"]]
    hair = appearance.get("hair")
    if hair and hair.get("mesh"):
        vertices, faces = _read_mesh(folder / hair["mesh"], folder)
        hair = dict(hair, vertices=vertices, faces=faces)
    return {"skin_rgb": appearance["skin_rgb"], "lights": appearance["lights"], "hair": hair,
            "fabrics": [entry.get("fabric") for entry in meta["layers"]], "uv": uv}


def list_outfits(root):
    """Outfit folders under ``root`` (sorted by id); a clear error when there are none."""
    return list_folders(root, META, "outfit")


def read_meta(folder):
    """The validated ``outfit.json`` of an outfit folder."""
    meta_path = Path(folder) / META
    if not meta_path.exists():
        raise LgnprepError(f"{meta_path}: missing (not an outfit folder written by lgnprep combine)")
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as error:
        raise LgnprepError(f"{meta_path}: not valid JSON ({error})")
    missing = [key for key in REQUIRED if key not in meta]
    if missing:
        raise LgnprepError(f"{meta_path}: missing metadata {', '.join(map(repr, missing))}")
    if not meta["layers"] or meta["layers"][0].get("category") != BODY:
        raise LgnprepError(f"{meta_path}: layer 0 must be the body")
    return meta


def categories(meta):
    """Layer categories of an outfit, inside out (the body first)."""
    return [layer["category"] for layer in meta["layers"]]


def covers(meta):
    """Covering pairs ``[(outer, inner), ...]`` of an outfit, as layer indices."""
    return [tuple(pair) for pair in meta["covers"]]


def load_outfit(folder):
    """``(meta, [Layer, ...])`` of an outfit folder written by ``lgnprep combine``."""
    folder = Path(folder)
    meta = read_meta(folder)
    layers = []
    for entry in meta["layers"]:
        vertices, faces = _read_mesh(folder / entry["mesh"], folder)
        layers.append(Layer(entry.get("name", entry["category"]), entry["category"], vertices, faces))
    return meta, layers


def write_outfit(folder, meta, vertices, faces, uv=None, hair=None):
    """Write the layer meshes (and their texture coordinates, and the hair) and ``outfit.json``
    into ``folder`` (a temporary folder of :func:`lgnprep.io.atomic.atomic_folder`).
    ``meta["layers"][k]["mesh"]`` (and ``["uv"]``) name the files; ``hair``: ``(vertices, faces)``."""
    folder = Path(folder)
    for k, (entry, v, f) in enumerate(zip(meta["layers"], vertices, faces)):
        write_ply(folder / entry["mesh"], v, f)
        if uv is not None and uv[k] is not None:
            np.save(folder / entry["uv"], uv[k])
    if hair is not None:
        write_ply(folder / HAIR, *hair)
    (folder / META).write_text(json.dumps(meta, indent=1))
