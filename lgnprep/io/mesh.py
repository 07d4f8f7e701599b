"""Mesh loading with the checks real garment files need.

Real garments are untidy: quads, vertices split at UV seams, centimetres or decimetres, stray
vertices. :func:`load_mesh` reads OBJ/PLY/GLB/OFF through trimesh, triangulates, merges
vertices that share a position exactly (UV-seam splits), drops unreferenced vertices and faces
of zero area, converts to metres, and rejects what cannot be repaired with a
:class:`~lgnprep.errors.MeshError` that names the file.
"""

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from lgnprep.conventions import UNIT_SCALE
from lgnprep.errors import MeshError
from lgnprep.io.atomic import atomic_path
from lgnprep.geometry.topology import MeshTopology, mesh_topology

SUPPORTED_SUFFIXES = (".obj", ".ply", ".glb", ".gltf", ".off", ".stl")

#: Largest plausible extent of a garment or body, metres. Above it the file is in other units.
MAX_EXTENT_M = 3.0
#: Smallest plausible extent, metres. Below it the units flag is likely wrong.
MIN_EXTENT_M = 0.02


@dataclass
class LoadedMesh:
    """A cleaned triangle mesh in metres and what cleaning it took."""

    path: Path
    vertices: np.ndarray  # (V, 3) float64, metres
    faces: np.ndarray  # (F, 3) int64
    units: str  # units of the file
    merged_vertices: int  # vertices merged into another at the same position (UV seams)
    unreferenced_vertices: int  # dropped: no face uses them
    degenerate_faces: int  # dropped: zero area
    topology: MeshTopology

    def summary(self):
        """One line per fact, for the CLI."""
        t = self.topology
        extent = np.ptp(self.vertices, axis=0)
        lines = [
            f"{self.path}: {t.vertices} vertices, {t.faces} faces, units {self.units}",
            f"  extent (m): {extent[0]:.3f} x {extent[1]:.3f} x {extent[2]:.3f}",
            f"  boundary loops: {t.boundary_loops}, components: {t.components}, genus: {t.genus}",
            f"  non-manifold edges: {t.non_manifold_edges}, "
            f"inconsistently oriented edges: {t.inconsistent_edges}",
        ]
        repairs = [
            (self.merged_vertices, "vertices merged at UV seams"),
            (self.unreferenced_vertices, "unreferenced vertices dropped"),
            (self.degenerate_faces, "zero-area faces dropped"),
        ]
        lines += [f"  {count} {what}" for count, what in repairs if count]
        return "\n".join(lines)


def _read(path):
    if not path.exists():
        raise MeshError(f"{path}: no such file")
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise MeshError(
            f"{path}: unsupported format {path.suffix!r} (expected one of "
            f"{', '.join(SUPPORTED_SUFFIXES)})"
        )
    try:
        with warnings.catch_warnings():  # trimesh's UV handling warns on untextured files
            warnings.simplefilter("ignore", RuntimeWarning)
            mesh = trimesh.load(
                path, process=False, force="mesh", maintain_order=True, skip_materials=True
            )
    except IndexError as error:
        if path.suffix.lower() == ".obj":  # trimesh's OBJ reader indexes faces into vertices
            raise MeshError(f"{path}: a face references a vertex that does not exist ({error})")
        raise MeshError(f"{path}: cannot be read as a mesh (IndexError: {error})")
    except Exception as error:
        raise MeshError(f"{path}: cannot be read as a mesh ({type(error).__name__}: {error})")
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    return vertices, faces.reshape(-1, 3)


def clean_mesh(vertices, faces, name="mesh", merge_tolerance=0.0):
    """Validate and repair raw arrays; see :func:`load_mesh`. ``name`` prefixes errors.

    Vertices at the same position are merged; with ``merge_tolerance > 0`` (metres), also those
    that fall in the same cell of a grid that fine (for cut points computed twice, once from
    each face of an edge, which can differ in the last bits).

    Returns
    -------
    vertices : (V', 3) float64
    faces : (F', 3) int64
    counts : dict
        ``merged_vertices``, ``unreferenced_vertices``, ``degenerate_faces``.
    """
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise MeshError(f"{name}: no faces (expected a triangle or polygon mesh)")
    if faces.min() < 0 or faces.max() >= len(vertices):
        bad = int(np.count_nonzero((faces < 0).any(axis=1) | (faces >= len(vertices)).any(axis=1)))
        raise MeshError(
            f"{name}: {bad} faces reference missing vertices (expected indices < {len(vertices):,})"
        )
    finite = np.isfinite(vertices).all(axis=1)
    if not finite.all():
        first = int(np.flatnonzero(~finite)[0])
        raise MeshError(
            f"{name}: {np.count_nonzero(~finite)} vertices have NaN or inf coordinates "
            f"(first: vertex {first})"
        )
    keys = np.round(vertices / merge_tolerance) if merge_tolerance > 0 else vertices
    _, first_index, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    unique = vertices[first_index]
    order = np.argsort(first_index)  # keep the file's vertex order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    merged = len(vertices) - len(unique)
    vertices, faces = unique[order], rank[inverse.reshape(-1)][faces]
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    scale = float(np.ptp(vertices, axis=0).max())
    degenerate = area <= (1e-12 * scale) ** 2
    if degenerate.all():
        raise MeshError(f"{name}: all {len(faces)} faces have zero area")
    faces = faces[~degenerate]
    used = np.zeros(len(vertices), dtype=bool)
    used[faces] = True
    remap = np.cumsum(used) - 1
    counts = {
        "merged_vertices": int(merged),
        "unreferenced_vertices": int(np.count_nonzero(~used)),
        "degenerate_faces": int(np.count_nonzero(degenerate)),
    }
    return vertices[used], remap[faces], counts


def check_units(extent, units, name):
    """Raise unless a mesh of ``extent`` (longest side, file units) is plausible in ``units``.

    With ``units=None`` the file must already be in metres; a mesh taller than
    :data:`MAX_EXTENT_M` is refused with the candidate units instead of being guessed at.
    """
    if units is not None and units not in UNIT_SCALE:
        raise MeshError(f"{name}: unknown units {units!r} (expected one of {', '.join(UNIT_SCALE)})")
    metres = extent * UNIT_SCALE[units or "m"]
    if metres > MAX_EXTENT_M:
        hints = [u for u, s in UNIT_SCALE.items() if MIN_EXTENT_M <= extent * s <= MAX_EXTENT_M]
        raise MeshError(
            f"{name}: {extent:.4g} units across, which is {metres:.3g} m in "
            f"{units or 'm (the default)'}: too large for a person or garment; pass the file's "
            f"units (--units {'|'.join(hints) or 'cm|mm|dm|m'})"
        )
    if metres < MIN_EXTENT_M:
        raise MeshError(
            f"{name}: {extent:.4g} units across is only {metres:.3g} m in {units or 'm'}: "
            f"the units are likely wrong (--units cm|mm|dm|m)"
        )


def load_mesh(path, units=None):
    """Load a triangle mesh, clean it and convert it to metres.

    Parameters
    ----------
    path : str or Path
        OBJ, PLY, GLB/GLTF, OFF or STL file. Polygons are triangulated.
    units : {'m', 'dm', 'cm', 'mm'}, optional
        Units of the file. Without it the file must be in metres, and an implausibly large mesh
        is refused rather than rescaled by guess.

    Returns
    -------
    LoadedMesh

    Raises
    ------
    MeshError
        Missing or unreadable file, no faces, NaN/inf coordinates, out-of-range indices, zero
        total area, or implausible size for the given units.
    """
    path = Path(path)
    vertices, faces = _read(path)
    vertices, faces, counts = clean_mesh(vertices, faces, name=str(path))
    check_units(float(np.ptp(vertices, axis=0).max()), units, str(path))
    vertices = vertices * UNIT_SCALE[units or "m"]
    return LoadedMesh(
        path=path,
        vertices=vertices,
        faces=faces,
        units=units or "m",
        topology=mesh_topology(faces, len(vertices)),
        **counts,
    )


def write_ply(path, vertices, faces):
    """Write a binary little-endian PLY with float64 vertices (trimesh's writer rounds to float32),
    atomically.

    Parameters
    ----------
    path : str or Path
    vertices : (V, 3) float
    faces : (F, 3) int
    """
    vertices = np.ascontiguousarray(vertices, dtype="<f8")
    faces = np.ascontiguousarray(faces, dtype="<i4")
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment lgnprep: metres, +Y up, +Z front\n"
        f"element vertex {len(vertices)}\nproperty double x\nproperty double y\nproperty double z\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    records = np.empty(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    records["n"] = 3
    records["v"] = faces
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        handle.write(header.encode("ascii"))
        handle.write(vertices.tobytes())
        handle.write(records.tobytes())
