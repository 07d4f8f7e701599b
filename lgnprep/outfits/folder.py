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

from lgnprep.categories import BODY, CATEGORIES
from lgnprep.errors import LgnprepError
from lgnprep.io.atomic import list_folders
from lgnprep.io.mesh import MAX_FACES_CEILING, check_mesh_size, write_ply
from lgnprep.io.safety import MAX_TEXT_BYTES, confined, quote, read_text, safe_component, within_parent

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


def pattern_name(index, category):
    """The file of a layer's graded sewing pattern ``(F, 3, 2) float64`` (the layered drape's
    rest shape, written when the garment was graded for the outfit's body)."""
    return f"layer_{index:02d}_{category}_pattern.npy"


def uv_name(index, category):
    """File name of layer ``index``'s texture coordinates."""
    return f"layer_{index:02d}_{category}_uv.npy"


HAIR = "hair.ply"


def _read_mesh(folder, name, key):
    """``(vertices (V, 3) float64, faces (F, 3) int64)`` of the mesh ``name`` that an outfit
    lists under ``key`` (confined to its folder), or an error naming the file and what is wrong."""
    import trimesh

    folder = Path(folder)
    path = confined(folder, name, folder / META, key)
    if not path.exists():
        raise LgnprepError(f"{path}: missing (listed in {folder / META})")
    check_mesh_size(path, MAX_FACES_CEILING, flag=None)  # from its header, before it is parsed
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
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise LgnprepError(f"{path}: faces reference missing vertices (expected indices < {len(vertices):,})")
    return vertices, faces


def load_appearance(folder, meta):
    """What an outfit looks like: ``{"skin_rgb", "lights", "hair": {"style", "rgb", "vertices",
    "faces"} or None, "fabrics": [per layer fabric or None], "uv": [per layer (F, 3, 2) or None]}``;
    None for an outfit written without one (analytic test outfits)."""
    folder = Path(folder)
    appearance = meta.get("appearance")
    if not appearance:
        return None
    uv = [_read_uv(folder, k, entry) for k, entry in enumerate(meta["layers"])]
    hair = appearance.get("hair")
    if hair and hair.get("mesh"):
        vertices, faces = _read_mesh(folder, hair["mesh"], "appearance.hair.mesh")
        hair = dict(hair, vertices=vertices, faces=faces)
    return {"skin_rgb": appearance["skin_rgb"], "lights": appearance["lights"], "hair": hair,
            "fabrics": [entry.get("fabric") for entry in meta["layers"]], "uv": uv}


def _read_uv(folder, index, entry):
    """Layer ``index``'s texture coordinates ``(F, 3, 2)``, or None when it has none."""
    if not entry.get("uv"):
        return None
    path = confined(folder, entry["uv"], Path(folder) / META, f"layers[{index}].uv")
    try:
        uv = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as error:
        raise LgnprepError(f"{path}: not a readable .npy array ({' '.join(str(error).split())[:120]})")
    if uv.ndim != 3 or uv.shape[1:] != (3, 2) or not np.isfinite(uv).all():
        raise LgnprepError(f"{path}: shape {uv.shape}, expected finite (F, 3, 2) texture coordinates")
    return uv


def list_outfits(root):
    """Outfit folders under ``root`` (sorted by id); a clear error when there are none."""
    return list_folders(root, META, "outfit")


def read_meta(folder):
    """The validated ``outfit.json`` of an outfit folder."""
    meta_path = within_parent(folder, "outfit") / META
    if not meta_path.exists():
        raise LgnprepError(f"{meta_path}: missing (not an outfit folder written by lgnprep combine)")
    confined(folder, META, meta_path, META)
    try:
        meta = json.loads(read_text(meta_path, "outfit.json"))
    except json.JSONDecodeError as error:
        raise LgnprepError(f"{meta_path}: not valid JSON ({error})")
    check_meta(meta, meta_path)
    return meta


def check_meta(meta, meta_path):
    """Validate an ``outfit.json`` mapping: types, the layers, the covering pairs against the
    layer count, the id against its folder's name; one-line errors naming the file and the key."""
    if not isinstance(meta, dict):
        raise LgnprepError(f"{meta_path}: expected a JSON object, got {type(meta).__name__}")
    missing = [key for key in REQUIRED if key not in meta]
    if missing:
        raise LgnprepError(f"{meta_path}: missing metadata {', '.join(map(repr, missing))}")
    outfit_id = safe_component(meta["id"], meta_path, "key 'id'")
    if outfit_id != Path(meta_path).parent.name:
        raise LgnprepError(f"{meta_path}: key 'id' is {quote(outfit_id)} but the folder is "
                           f"{quote(Path(meta_path).parent.name)} (they must agree)")
    if not isinstance(meta["pose"], str):
        raise LgnprepError(f"{meta_path}: key 'pose': expected a string, got {quote(meta['pose'])}")
    layers = meta["layers"]
    if not isinstance(layers, list) or not layers:
        raise LgnprepError(f"{meta_path}: key 'layers': expected a non-empty list, got {quote(layers)}")
    for k, entry in enumerate(layers):
        if not isinstance(entry, dict):
            raise LgnprepError(f"{meta_path}: key 'layers'[{k}]: expected an object, got {quote(entry)}")
        category = entry.get("category")
        allowed = (BODY,) if k == 0 else CATEGORIES
        if category not in allowed:
            raise LgnprepError(f"{meta_path}: key 'layers'[{k}].category: {quote(category)} (expected "
                               f"{'the body' if k == 0 else 'one of ' + ', '.join(CATEGORIES)})")
        if not isinstance(entry.get("mesh"), str):
            raise LgnprepError(f"{meta_path}: key 'layers'[{k}].mesh: expected a file name, got "
                               f"{quote(entry.get('mesh'))}")
    pairs = meta["covers"]
    if not isinstance(pairs, list):
        raise LgnprepError(f"{meta_path}: key 'covers': expected a list of [outer, inner] pairs, got {quote(pairs)}")
    for k, pair in enumerate(pairs):
        valid = (isinstance(pair, list) and len(pair) == 2
                 and all(isinstance(v, int) and not isinstance(v, bool) for v in pair))
        if not valid or not (1 <= pair[0] < len(layers) and 0 <= pair[1] < len(layers) and pair[0] != pair[1]):
            raise LgnprepError(f"{meta_path}: key 'covers'[{k}]: {quote(pair)} (expected [outer, inner] layer "
                               f"indices, outer 1..{len(layers) - 1}, inner 0..{len(layers) - 1}, different)")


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
    for k, entry in enumerate(meta["layers"]):
        vertices, faces = _read_mesh(folder, entry["mesh"], f"layers[{k}].mesh")
        layers.append(Layer(entry.get("name", entry["category"]), entry["category"], vertices, faces))
    return meta, layers


def write_outfit(folder, meta, vertices, faces, uv=None, hair=None):
    """Write the layer meshes (and their texture coordinates, and the hair) and ``outfit.json``
    into ``folder`` (a temporary folder of :func:`lgnprep.io.atomic.atomic_folder`).
    ``meta["layers"][k]["mesh"]`` (and ``["uv"]``) name the files; ``hair``: ``(vertices, faces)``."""
    folder = Path(folder)
    text = json.dumps(meta, indent=1)
    if len(text.encode()) > MAX_TEXT_BYTES:  # its reader would refuse it: nothing is written
        raise LgnprepError(f"outfit {meta['id']}: its {META} would hold {len(text.encode()):,} bytes, more than "
                           f"its reader accepts ({MAX_TEXT_BYTES:,}); not written")
    for k, (entry, v, f) in enumerate(zip(meta["layers"], vertices, faces)):
        write_ply(folder / entry["mesh"], v, f)
        if uv is not None and uv[k] is not None:
            np.save(folder / entry["uv"], uv[k])
    if hair is not None:
        write_ply(folder / HAIR, *hair)
    (folder / META).write_text(text)
