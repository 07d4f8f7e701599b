"""Mesh loading with the checks real garment files need.

Real garments are untidy: quads, vertices split at UV seams, centimetres or decimetres, stray
vertices. :func:`load_mesh` reads OBJ/PLY/GLB/OFF through trimesh, triangulates, merges
vertices that share a position exactly (UV-seam splits), drops unreferenced vertices and faces
of zero area, converts to metres, and rejects what cannot be repaired with a
:class:`~lgnprep.errors.MeshError` that names the file.

Before a file is parsed, :func:`check_mesh_size` reads how many vertices and faces it declares
(the PLY, OFF, binary STL and glTF headers; OBJ and ASCII STL lines counted without parsing a
number) and refuses a mesh above :data:`MAX_FACES` (``garments import --max-faces`` raises it,
up to :data:`MAX_FACES_CEILING`): trimesh would otherwise parse millions of faces for minutes
and allocate gigabytes for a garment that needs a few thousand.
"""

import json
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from lgnprep.conventions import UNIT_SCALE
from lgnprep.errors import MeshError
from lgnprep.io.atomic import atomic_path
from lgnprep.io.safety import confined, is_regular_file
from lgnprep.geometry.topology import MeshTopology, mesh_topology

SUPPORTED_SUFFIXES = (".obj", ".ply", ".glb", ".gltf", ".off", ".stl")

#: Largest plausible extent of a garment or body, metres. Above it the file is in other units.
MAX_EXTENT_M = 3.0
#: Smallest plausible extent, metres. Below it the units flag is likely wrong.
MIN_EXTENT_M = 0.02
#: Most faces, and most vertices, a mesh file may declare (a garment of 1 cm edges has about
#: 30,000 faces; anny's body 38,000).
MAX_FACES = 500_000
#: The most ``--max-faces`` may allow, and what the library's readers accept.
MAX_FACES_CEILING = 5_000_000
#: Bytes read at a time when OBJ and ASCII STL lines are counted.
_BLOCK = 8 * 2**20
#: Longest PLY or OFF header read, and largest glTF JSON.
_MAX_HEADER = 2**16
_MAX_GLTF_JSON = 16 * 2**20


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


def _count(path, patterns, stop):
    """How often each of ``patterns`` (bytes, all of one length, e.g. ``b"\\nf "``: a line starting
    ``f``) occurs in ``path``, counted block by block without parsing (the file starts as if after
    a newline); stops once a count passes ``stop``."""
    counts = dict.fromkeys(patterns, 0)
    tail = b"\n"
    with open(path, "rb") as handle:
        while True:
            block = handle.read(_BLOCK)
            if not block:
                return counts
            data = tail + block
            for pattern in patterns:
                counts[pattern] += data.count(pattern)
            # the last bytes start the next block's search: a pattern split across two blocks is
            # found there, and they are too few to hold a whole pattern that was counted already
            tail = data[-(max(map(len, patterns)) - 1):]
            if max(counts.values()) > stop:
                return counts


def _ply_counts(handle, path):
    header = handle.read(_MAX_HEADER)
    end = header.find(b"end_header")
    if not header.startswith(b"ply") or end < 0:
        raise MeshError(f"{path}: cannot be read as a mesh (not a PLY file: no 'ply' ... 'end_header' header in "
                        f"its first {_MAX_HEADER:,} bytes)")
    counts = {}
    for line in header[:end].decode("ascii", "replace").splitlines():
        tokens = line.split()
        if len(tokens) == 3 and tokens[0] == "element":
            try:
                counts[tokens[1]] = int(tokens[2])
            except ValueError:
                raise MeshError(f"{path}: cannot be read as a mesh (PLY header line {line[:80]!r}: the count is not "
                                "a number)") from None
    return counts.get("vertex", 0), counts.get("face", 0) + counts.get("tristrips", 0)


def _off_counts(handle, path):
    tokens = []
    for line in handle.read(_MAX_HEADER).decode("ascii", "replace").splitlines():
        tokens += line.split("#", 1)[0].split()
        if len(tokens) >= 3:
            break
    if tokens[:1] and tokens[0].endswith("OFF"):
        tokens = tokens[1:]
    try:
        return int(tokens[0]), int(tokens[1])
    except (IndexError, ValueError):
        raise MeshError(f"{path}: cannot be read as a mesh (not an OFF file: no vertex and face counts after "
                        "'OFF')") from None


def _gltf_counts(path, document):
    """Vertices and triangles of a glTF document; its buffers must lie beside it."""
    try:
        accessors = document.get("accessors", [])
        vertices = faces = 0
        for mesh in document.get("meshes", []):
            for primitive in mesh.get("primitives", []):
                points = int(accessors[primitive["attributes"]["POSITION"]]["count"])
                vertices += points
                indices = primitive.get("indices")
                faces += (int(accessors[indices]["count"]) if indices is not None else points) // 3
        uris = [entry["uri"] for entry in document.get("buffers", []) + document.get("images", []) if "uri" in entry]
    except (AttributeError, KeyError, IndexError, TypeError, ValueError) as error:
        raise MeshError(f"{path}: cannot be read as a mesh (not a glTF mesh: {type(error).__name__} in its JSON: "
                        f"{' '.join(str(error).split())[:80]})") from None
    for k, uri in enumerate(uris):
        if not (isinstance(uri, str) and uri.startswith("data:")):
            confined(path.parent, uri, path, f"buffer or image uri [{k}]")
    return vertices, faces


def declared_size(path, stop=MAX_FACES_CEILING):
    """``(vertices or None, faces)`` that the mesh file ``path`` declares, from its header (PLY,
    OFF, binary STL, glTF) or its line counts (OBJ, ASCII STL), before anything is parsed.
    Counting lines stops once a count passes ``stop`` (the counts are then lower bounds). An STL
    declares no shared vertices: None."""
    suffix = path.suffix.lower()
    with open(path, "rb") as handle:
        if suffix == ".ply":
            return _ply_counts(handle, path)
        if suffix == ".off":
            return _off_counts(handle, path)
        if suffix == ".stl":
            start = handle.read(84)
            size = path.stat().st_size
            if len(start) == 84 and size == 84 + 50 * struct.unpack("<I", start[80:])[0]:
                return None, struct.unpack("<I", start[80:])[0]
            return None, _count(path, (b"endfacet",), stop)[b"endfacet"]
        if suffix == ".glb":
            magic, _, _, length, kind = struct.unpack("<4sIIII", handle.read(20).ljust(20, b"\0"))
            if magic != b"glTF" or kind != 0x4E4F534A or length > _MAX_GLTF_JSON:
                raise MeshError(f"{path}: cannot be read as a mesh (not a GLB file: no glTF header with a JSON "
                                f"chunk of at most {_MAX_GLTF_JSON:,} bytes)")
            text = handle.read(length)
        elif suffix == ".gltf":
            if path.stat().st_size > _MAX_GLTF_JSON:
                raise MeshError(f"{path}: {path.stat().st_size:,} bytes, more than a glTF file may hold "
                                f"({_MAX_GLTF_JSON:,}; its buffers belong in .bin files)")
            text = handle.read()
        else:
            counts = _count(path, (b"\nv ", b"\nv\t", b"\nf ", b"\nf\t"), stop)
            return counts[b"\nv "] + counts[b"\nv\t"], counts[b"\nf "] + counts[b"\nf\t"]
    try:
        document = json.loads(text)
    except ValueError as error:
        raise MeshError(f"{path}: cannot be read as a mesh (not a glTF file: "
                        f"{' '.join(str(error).split())[:80]})") from None
    return _gltf_counts(path, document if isinstance(document, dict) else {})


def check_mesh_size(path, max_faces=MAX_FACES, flag="--max-faces"):
    """Raise unless the mesh file ``path`` declares at most ``max_faces`` faces and as many
    vertices (:func:`declared_size`: its header, before it is parsed). ``flag`` names the option
    that raises the limit, if the caller has one."""
    path = Path(path)
    vertices, faces = declared_size(path, stop=max_faces)
    for count, what in ((faces, "faces"), (vertices, "vertices")):
        if count is not None and count > max_faces:
            raise MeshError(f"{path}: at least {count:,} {what}, more than a mesh may have here ({max_faces:,}"
                            + (f"; {flag} N raises it, up to {MAX_FACES_CEILING:,}" if flag else "")
                            + "): refused before it is parsed")


def _read(path, max_faces=MAX_FACES):
    if not path.exists():
        raise MeshError(f"{path}: no such file")
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise MeshError(
            f"{path}: unsupported format {path.suffix!r} (expected one of "
            f"{', '.join(SUPPORTED_SUFFIXES)})"
        )
    if not is_regular_file(path):  # a FIFO or a device would hang or never end the header's read
        raise MeshError(f"{path}: not a regular file (a mesh must be one)")
    check_mesh_size(path, max_faces)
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


def load_mesh(path, units=None, max_faces=MAX_FACES):
    """Load a triangle mesh, clean it and convert it to metres.

    Parameters
    ----------
    path : str or Path
        OBJ, PLY, GLB/GLTF, OFF or STL file. Polygons are triangulated.
    units : {'m', 'dm', 'cm', 'mm'}, optional
        Units of the file. Without it the file must be in metres, and an implausibly large mesh
        is refused rather than rescaled by guess.
    max_faces : int
        Most faces (and vertices) the file may declare (:func:`check_mesh_size`).

    Returns
    -------
    LoadedMesh

    Raises
    ------
    MeshError
        Missing or unreadable file, more than ``max_faces`` faces or vertices, no faces, NaN/inf
        coordinates, out-of-range indices, zero total area, or implausible size for the given
        units.
    """
    path = Path(path)
    vertices, faces = _read(path, max_faces)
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
