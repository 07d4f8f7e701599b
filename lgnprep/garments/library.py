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

:func:`load_garment` reads a library as a stranger's: the mesh's header is checked against
:data:`~lgnprep.io.mesh.MAX_FACES_CEILING` before it is parsed, every array's header (shape and
dtype kind) before its data (:mod:`lgnprep.io.arrays`), skinning weights must be finite,
non-negative and sum to 1, and ``cloth.config.drape`` is range-checked
(:meth:`~lgnprep.garments.drape.DrapeSettings.from_dict`). Its bone labels are compared with the
body's skeleton where the body is built (:func:`check_bone_labels`).
"""

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh
import yaml

from lgnprep.appearance.fabric import fabric_texture
from lgnprep.appearance.uv import box_uv
from lgnprep.categories import CATEGORIES, LENGTHS, SLEEVED, SLEEVES
from lgnprep.errors import LgnprepError
from lgnprep.garments.drape import DrapeSettings
from lgnprep.garments.engine import laid_face_by_face
from lgnprep.garments.makehuman import BASE_VERTICES
from lgnprep.io.atomic import atomic_folder, list_folders, write_png
from lgnprep.io.checksum import sha256_file
from lgnprep.io.arrays import read_npy, read_npz
from lgnprep.io.mesh import MAX_FACES_CEILING, check_mesh_size, write_ply
from lgnprep.io.safety import confined, quote, read_yaml, safe_component, within_parent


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
                 pattern=None, sewing=None):
    """Write one garment folder atomically (a temporary folder renamed when complete).

    ``fabric``: its fabric parameters (:func:`lgnprep.appearance.fabric.sample_fabric`).
    ``pattern``: its sewing pattern ``(F, 3, 2)``, written as ``pattern.npy``; the texture
    coordinates are then the pattern's (the fabric follows the panels), else, or for a pattern
    of faces laid flat one by one (:func:`~lgnprep.garments.engine.laid_face_by_face`: the print
    would break at every edge), they are computed here (:func:`lgnprep.appearance.uv.box_uv`).
    ``sewing``: a designed pattern's readable file (panels and stitches,
    :meth:`lgnprep.garments.design.Pattern.as_dict`), written as ``pattern.json``.
    """

    folder = Path(folder)
    with atomic_folder(folder, "garment.yaml") as tmp:
        mesh_path = tmp / "mesh.ply"
        write_ply(mesh_path, vertices, faces)
        np.savez(tmp / "skinning.npz", bones=bones, weights=weights, bone_labels=np.array(bone_labels))
        if pattern is not None:
            np.save(tmp / "pattern.npy", np.asarray(pattern, dtype=np.float64))
            meta = dict(meta, pattern="pattern.npy")
        if pattern is not None and not laid_face_by_face(pattern):
            np.save(tmp / "uv.npy", np.asarray(pattern, dtype=np.float32))
        else:
            np.save(tmp / "uv.npy", box_uv(np.asarray(vertices, np.float64), np.asarray(faces, np.int64)))
        if sewing:
            (tmp / "pattern.json").write_text(json.dumps(sewing, indent=1))
            meta = dict(meta, sewing="pattern.json")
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
    folder = within_parent(folder, "garment")
    meta_path = folder / "garment.yaml"
    if not meta_path.exists():
        raise LgnprepError(f"{meta_path}: missing (every garment folder needs garment.yaml)")
    confined(folder, "garment.yaml", meta_path, "garment.yaml")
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
    check_mesh_size(mesh_path, MAX_FACES_CEILING, flag=None)
    try:
        mesh = trimesh.load(mesh_path, process=False, force="mesh")
    except Exception as error:  # noqa: BLE001 - trimesh's readers fail in many ways; name the file
        raise LgnprepError(f"{mesh_path}: cannot be read as a mesh ({type(error).__name__})") from error
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(faces) == 0:
        raise LgnprepError(f"{mesh_path}: empty mesh (no faces)")
    if not np.isfinite(vertices).all():
        raise LgnprepError(f"{mesh_path}: {np.count_nonzero(~np.isfinite(vertices).all(axis=1))} vertices have NaN "
                           "or infinite coordinates")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise LgnprepError(f"{mesh_path}: faces reference missing vertices (expected indices < {len(vertices):,})")
    drape_settings(meta, meta_path)  # a file sets them: range-checked when the library is read
    skin_path = confined(folder, "skinning.npz", meta_path, "skinning.npz")
    if not skin_path.exists():
        raise LgnprepError(f"{skin_path}: missing (the garment is not bound to a body)")
    skin = read_npz(skin_path, {"bones": ("iu", (len(vertices), (1, MAX_BONES_PER_VERTEX))),
                                "weights": ("f", (len(vertices), (1, MAX_BONES_PER_VERTEX))),
                                "bone_labels": ("U", ((1, MAX_BONES),))})
    check_skinning(skin, skin_path)
    mhclo = {}
    mhclo_path = confined(folder, "mhclo.npz", meta_path, "mhclo.npz")
    if mhclo_path.exists():
        mhclo = read_npz(mhclo_path, {"indices": ("iu", (len(vertices), 3)), "weights": ("f", (len(vertices), 3)),
                                      "offsets": ("f", (len(vertices), 3)), "scale_refs": ("f", (3, 3))})
        check_mhclo(mhclo, mhclo_path)
    uv_path = confined(folder, "uv.npy", meta_path, "uv.npy")
    if uv_path.exists():
        uv = _corners(uv_path, len(faces), "texture coordinates")
    else:  # a library made before textures

        uv = box_uv(vertices, faces)
    pattern = None
    if meta.get("pattern") is not None:
        pattern_path = confined(folder, meta["pattern"], meta_path, "key 'pattern'")
        if not pattern_path.exists():
            raise LgnprepError(f"{pattern_path}: missing (garment.yaml names it as the pattern)")
        pattern = _corners(pattern_path, len(faces), "pattern coordinates").astype(np.float64)
    return Garment(
        path=folder, meta=meta, vertices=vertices, faces=faces, bones=skin["bones"].astype(np.int64),
        weights=skin["weights"].astype(np.float64), bone_labels=[str(b) for b in skin["bone_labels"]], mhclo=mhclo,
        uv=uv, pattern=pattern,
    )


#: Skinning limits: bones per vertex (lgnprep keeps 4), bones of a skeleton (anny has 163).
MAX_BONES_PER_VERTEX = 64
MAX_BONES = 4096
#: How far a vertex's skinning weights may sum from 1.
WEIGHT_SUM_TOLERANCE = 1e-3


def _corners(path, face_count, what):
    """A finite ``(F, 3, 2)`` float array of per-face-corner coordinates (uv, pattern), its
    header checked before it is read."""
    array = read_npy(path, "f", (face_count, 3, 2))
    bad = ~np.isfinite(array).all(axis=(1, 2))
    if bad.any():
        raise LgnprepError(f"{path}: {np.count_nonzero(bad)} faces have NaN or infinite {what} (first: face "
                           f"{int(np.flatnonzero(bad)[0])})")
    return array


def check_skinning(skin, path):
    """Raise unless ``skin`` (``bones (V, K)``, ``weights (V, K)``, ``bone_labels (B,)``, read from
    ``path``) is a skinning: bone indices into the labels, the labels distinct, weights finite,
    non-negative and summing to 1 per vertex."""
    bones, weights, labels = skin["bones"], skin["weights"], skin["bone_labels"]
    if bones.shape != weights.shape:
        raise LgnprepError(f"{path}: bones {bones.shape} and weights {weights.shape} differ in shape")
    if len(bones) and (bones.min() < 0 or bones.max() >= len(labels)):
        raise LgnprepError(f"{path}: bone indices outside 0..{len(labels) - 1}")
    if len(set(labels.tolist())) != len(labels):
        raise LgnprepError(f"{path}: bone_labels repeat a name (expected one label per bone)")
    for bad, what in ((~np.isfinite(weights).all(axis=1), "NaN or infinite"), ((weights < 0).any(axis=1), "negative")):
        if bad.any():
            raise LgnprepError(f"{path}: {np.count_nonzero(bad)} vertices have {what} skinning weights (first: vertex "
                               f"{int(np.flatnonzero(bad)[0])}); expected weights in [0, 1] summing to 1")
    sums = weights.sum(axis=1)
    off = np.abs(sums - 1) > WEIGHT_SUM_TOLERANCE
    if off.any():
        first = int(np.flatnonzero(off)[0])
        raise LgnprepError(f"{path}: the skinning weights of {np.count_nonzero(off)} vertices do not sum to 1 (first: "
                           f"vertex {first}, {sums[first]:.4g})")


def check_bone_labels(garment, labels):
    """Raise unless ``garment``'s skinning names the bones ``labels`` (the body's, in order):
    its bone indices mean those bones."""
    labels = list(labels)
    if garment.bone_labels != labels:
        mismatch = next((k for k, (a, b) in enumerate(zip(garment.bone_labels, labels)) if a != b),
                        min(len(garment.bone_labels), len(labels)))
        found = garment.bone_labels[mismatch] if mismatch < len(garment.bone_labels) else "nothing"
        wanted = labels[mismatch] if mismatch < len(labels) else "nothing"
        raise LgnprepError(f"{garment.path / 'skinning.npz'}: bone_labels are not the body's skeleton "
                           f"({len(garment.bone_labels)} bones, the body has {len(labels)}; bone {mismatch} is "
                           f"{quote(found)}, the body's is {quote(wanted)})")


def check_mhclo(rows, path):
    """Raise unless the MakeHuman rows of ``path`` index the base mesh and hold finite numbers."""
    refs = rows["scale_refs"]
    if rows["indices"].size and (rows["indices"].min() < 0 or rows["indices"].max() >= BASE_VERTICES):
        raise LgnprepError(f"{path}: indices outside the base mesh's 0..{BASE_VERTICES - 1}")
    if not all(np.isfinite(rows[key]).all() for key in ("weights", "offsets", "scale_refs")):
        raise LgnprepError(f"{path}: NaN or infinite weights, offsets or scale_refs")
    ends = refs[:, :2]
    if (ends != np.round(ends)).any() or ends.min() < 0 or ends.max() >= BASE_VERTICES or not (refs[:, 2] > 0).all():
        raise LgnprepError(f"{path}: scale_refs rows must be two base-mesh vertices in 0..{BASE_VERTICES - 1} and a "
                           "positive reference length")


def drape_settings(meta, meta_path):
    """The :class:`~lgnprep.garments.drape.DrapeSettings` a garment.yaml records
    (``cloth.config.drape``), range-checked; the defaults when it records none."""
    cloth = meta.get("cloth")
    config = cloth.get("config") if isinstance(cloth, dict) else None
    if (cloth is not None and not isinstance(cloth, dict)) or (config is not None and not isinstance(config, dict)):
        raise LgnprepError(f"{meta_path}: key 'cloth' and its 'config': expected mappings")
    recorded = (config or {}).get("drape")
    return DrapeSettings.from_dict(recorded, f"{meta_path}: key 'cloth.config.drape'") if recorded else DrapeSettings()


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
