"""The garment library on disk: one folder per garment (see ``docs/garments.md``).

```
LIB/<garment_id>/
  mesh.ply        the garment, metres, lgnprep's frame, in the pose of the body it is bound to
  garment.yaml    category, sleeve/length, units, source, licence, body, sha256 of mesh.ply
  skinning.npz    bones (V, K) int64, weights (V, K) float64, bone_labels (B,) str
  uv.npy          (F, 3, 2) float32: texture coordinates (metres) of each face's corners
  pattern.npy     (F, 3, 2) float64: the flat sewing-pattern coordinates (metres) of each face's
                  corners, the cloth's rest state (synthesized garments; garment.yaml's ``pattern``)
  fabric.png      one tile of its fabric (garment.yaml's appearance.fabric; for people to look at)
  mhclo.npz       MakeHuman fitting rows, for garments imported through .mhclo (optional)
```
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh
import yaml

from lgnprep.appearance.fabric import fabric_texture
from lgnprep.appearance.uv import box_uv
from lgnprep.categories import CATEGORIES, LENGTHS, SLEEVED, SLEEVES
from lgnprep.errors import LgnprepError
from lgnprep.io.atomic import atomic_folder, list_folders, write_png
from lgnprep.io.checksum import sha256_file
from lgnprep.io.mesh import write_ply
from lgnprep.io.safety import confined, quote, read_yaml, safe_component


def check_variant(category, sleeve=None, length=None, name="garment"):
    """Validate category and variant; returns ``(sleeve, length)`` with defaults applied."""
    if category not in CATEGORIES:
        raise LgnprepError(f"{name}: unknown category {category!r} (expected one of {', '.join(CATEGORIES)})")
    if category in SLEEVED:
        if sleeve not in SLEEVES:
            raise LgnprepError(f"{name}: a {category} needs --sleeve {'|'.join(SLEEVES)}, got {sleeve!r}")
        if length is not None:
            raise LgnprepError(f"{name}: --length applies to pants only")
    elif category == "pant":
        if length not in LENGTHS:
            raise LgnprepError(f"{name}: a pant needs --length {'|'.join(LENGTHS)}, got {length!r}")
        if sleeve is not None:
            raise LgnprepError(f"{name}: --sleeve applies to shirts, coats and dresses only")
    elif sleeve is not None or length is not None:
        raise LgnprepError(f"{name}: a skirt has no sleeve or length variant")
    return sleeve, length


@dataclass
class Garment:
    """One garment of the library, loaded."""

    path: Path
    meta: dict
    vertices: np.ndarray  # (V, 3) float64
    faces: np.ndarray  # (F, 3) int64
    bones: np.ndarray  # (V, K) int64
    weights: np.ndarray  # (V, K) float64
    bone_labels: list
    mhclo: dict = field(default_factory=dict)
    uv: np.ndarray = None  # (F, 3, 2) float32
    pattern: np.ndarray = None  # (F, 3, 2) float64, flat panel coordinates (cloth garments)

    @property
    def fabric(self):
        """The garment's fabric parameters (:mod:`lgnprep.appearance.fabric`), or None."""
        return (self.meta.get("appearance") or {}).get("fabric")

    @property
    def id(self):
        return self.meta["id"]

    @property
    def category(self):
        return self.meta["category"]


def save_garment(folder, vertices, faces, meta, bones, weights, bone_labels, mhclo=None, fabric=None,
                 pattern=None):
    """Write one garment folder atomically (a temporary folder renamed when complete).

    ``fabric``: its fabric parameters (:func:`lgnprep.appearance.fabric.sample_fabric`).
    ``pattern``: its sewing pattern ``(F, 3, 2)``, written as ``pattern.npy``; the texture
    coordinates are then the pattern's (the fabric follows the panels), else they are computed
    here (:func:`lgnprep.appearance.uv.box_uv`).
    """

    folder = Path(folder)
    with atomic_folder(folder) as tmp:
        mesh_path = tmp / "mesh.ply"
        write_ply(mesh_path, vertices, faces)
        np.savez(tmp / "skinning.npz", bones=bones, weights=weights, bone_labels=np.array(bone_labels))
        if pattern is not None:
            np.save(tmp / "pattern.npy", np.asarray(pattern, dtype=np.float64))
            np.save(tmp / "uv.npy", np.asarray(pattern, dtype=np.float32))
            meta = dict(meta, pattern="pattern.npy")
        else:
            np.save(tmp / "uv.npy", box_uv(np.asarray(vertices, np.float64), np.asarray(faces, np.int64)))
        if mhclo:
            np.savez(tmp / "mhclo.npz", **mhclo)
        if fabric:
            write_png(tmp / "fabric.png", fabric_texture(fabric))
            meta = dict(meta, appearance={"fabric": fabric})
        meta = dict(meta, mesh="mesh.ply", sha256=sha256_file(mesh_path), units="m",
                    vertices=int(len(vertices)), faces=int(len(faces)))
        (tmp / "garment.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    return folder


REQUIRED_KEYS = ("id", "category", "units", "source", "licence", "body", "mesh", "sha256")


def load_garment(folder):
    """Read one garment folder, checking its metadata and mesh checksum."""
    folder = Path(folder)
    meta_path = folder / "garment.yaml"
    if not meta_path.exists():
        raise LgnprepError(f"{meta_path}: missing (every garment folder needs garment.yaml)")
    meta = read_yaml(meta_path, "garment.yaml") or {}
    if not isinstance(meta, dict):
        raise LgnprepError(f"{meta_path}: expected a mapping of keys, got {type(meta).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in meta]
    if missing:
        raise LgnprepError(f"{meta_path}: missing metadata {', '.join(missing)}")
    safe_component(meta["id"], meta_path, "key 'id'")
    check_variant(meta["category"], meta.get("sleeve"), meta.get("length"), str(meta_path))
    if meta["units"] != "m":
        raise LgnprepError(f"{meta_path}: units must be 'm' in a library (got {quote(meta['units'])})")
    mesh_path = confined(folder, meta["mesh"], meta_path, "key 'mesh'")
    if not mesh_path.exists():
        raise LgnprepError(f"{mesh_path}: missing")
    if sha256_file(mesh_path) != meta["sha256"]:
        raise LgnprepError(f"{mesh_path}: sha256 differs from garment.yaml (file changed?)")
    try:
        mesh = trimesh.load(mesh_path, process=False, force="mesh")
    except Exception as error:  # noqa: BLE001 - trimesh's readers fail in many ways; name the file
        raise LgnprepError(f"{mesh_path}: cannot be read as a mesh ({type(error).__name__})") from error
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(faces) == 0 or not np.isfinite(vertices).all():
        raise LgnprepError(f"{mesh_path}: empty mesh or NaN coordinates")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise LgnprepError(f"{mesh_path}: faces reference missing vertices (expected indices < {len(vertices):,})")
    skin = _load_arrays(folder, "skinning.npz", ("bones", "weights", "bone_labels"))
    if skin is None:
        raise LgnprepError(f"{folder / 'skinning.npz'}: missing (the garment is not bound to a body)")
    skin_path = folder / "skinning.npz"
    if len(skin["bones"]) != len(vertices) or skin["bones"].shape != skin["weights"].shape:
        raise LgnprepError(f"{skin_path}: {len(skin['bones'])} rows for {len(vertices)} vertices")
    if len(skin["bones"]) and (skin["bones"].min() < 0 or skin["bones"].max() >= len(skin["bone_labels"])):
        raise LgnprepError(f"{skin_path}: bone indices outside 0..{len(skin['bone_labels']) - 1}")
    mhclo = _load_arrays(folder, "mhclo.npz", ()) or {}
    uv_path = confined(folder, "uv.npy", meta_path, "uv.npy")
    if uv_path.exists():
        uv = _load_array(uv_path)
    else:  # a library made before textures

        uv = box_uv(vertices, faces)
    if uv.shape != (len(faces), 3, 2):
        raise LgnprepError(f"{uv_path}: shape {uv.shape}, expected ({len(faces)}, 3, 2)")
    pattern = None
    if meta.get("pattern") is not None:
        pattern_path = confined(folder, meta["pattern"], meta_path, "key 'pattern'")
        if not pattern_path.exists():
            raise LgnprepError(f"{pattern_path}: missing (garment.yaml names it as the pattern)")
        pattern = _load_array(pattern_path)
        if pattern.shape != (len(faces), 3, 2) or not np.isfinite(pattern).all():
            raise LgnprepError(f"{pattern_path}: shape {pattern.shape}, expected finite ({len(faces)}, 3, 2)")
    return Garment(
        path=folder, meta=meta, vertices=vertices, faces=faces, bones=skin["bones"],
        weights=skin["weights"], bone_labels=[str(b) for b in skin["bone_labels"]], mhclo=mhclo, uv=uv,
        pattern=pattern,
    )


def _load_array(path):
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError) as error:
        raise LgnprepError(f"{path}: not a readable .npy array ({' '.join(str(error).split())[:120]})")


def _load_arrays(folder, name, keys):
    """The arrays of ``folder/name`` (an .npz, confined to the folder) as a dict, None if absent."""
    path = confined(folder, name, Path(folder) / "garment.yaml", name)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, KeyError) as error:
        raise LgnprepError(f"{path}: not a readable .npz archive ({' '.join(str(error).split())[:120]})")
    missing = [key for key in keys if key not in arrays]
    if missing:
        raise LgnprepError(f"{path}: missing arrays {', '.join(missing)}")
    return arrays


def list_library(root):
    """Every garment folder under ``root`` (sorted by id)."""
    return list_folders(root, "garment.yaml", "garment")


def manifest_entries(library):
    """The library's garments as data-manifest inputs: id, category, source, licence, path, sha256."""
    entries = []
    for folder in list_library(library):
        garment = load_garment(folder)
        entries.append({"id": garment.id, "category": garment.category, "source": garment.meta["source"],
                        "licence": garment.meta["licence"], "path": str(folder / "mesh.ply"),
                        "sha256": garment.meta["sha256"]})
    return entries
