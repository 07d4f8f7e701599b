"""The outfit folder, written by ``lgnprep combine`` and read by every later stage.

```
OUTFITS/<outfit_id>/
  outfit.json                 id, combination, layers (category, name, mesh, source, ...), covers,
                              pose, body, seeds, clearance, measured penetration (docs/outfits.md)
  layer_<k>_<category>.ply    one mesh per layer, k = 0 the body; metres, float64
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
    import trimesh

    folder = Path(folder)
    meta = read_meta(folder)
    layers = []
    for entry in meta["layers"]:
        path = folder / entry["mesh"]
        if not path.exists():
            raise LgnprepError(f"{path}: missing (listed in {folder / META})")
        mesh = trimesh.load(path, process=False, force="mesh")
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        if len(mesh.faces) == 0:
            raise LgnprepError(f"{path}: empty mesh")
        if not np.isfinite(vertices).all():
            raise LgnprepError(f"{path}: NaN or infinite vertex coordinates")
        layers.append(Layer(entry.get("name", entry["category"]), entry["category"], vertices,
                            np.asarray(mesh.faces, dtype=np.int64)))
    return meta, layers


def write_outfit(folder, meta, vertices, faces):
    """Write the layer meshes and ``outfit.json`` into ``folder`` (a temporary folder of
    :func:`lgnprep.io.atomic.atomic_folder`). ``meta["layers"][k]["mesh"]`` names the files."""
    folder = Path(folder)
    for entry, v, f in zip(meta["layers"], vertices, faces):
        write_ply(folder / entry["mesh"], v, f)
    (folder / META).write_text(json.dumps(meta, indent=1))
