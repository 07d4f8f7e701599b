"""MakeHuman clothes (CC0) fitted to the anny body through their ``.mhclo`` files.

A clothes vertex is ``w1 v[i1] + w2 v[i2] + w3 v[i3] + offset * scale`` over the MakeHuman base
mesh "hm08" (19,158 vertices, helpers included), which anny's ``anny-full`` topology
reproduces for any phenotype. One ``i1 i2 i3 w1 w2 w3 dx dy dz`` row per ``v`` line of the
clothes' ``.obj``, after ``verts 0``. ``scale`` per axis is ``|v[a] - v[b]| / ref`` from the
``x_scale/y_scale/z_scale a b ref`` lines: ``ref`` and the offsets are in the base mesh's
decimetres, the base vertices here in metres, so ``offset * scale`` is in metres. MakeHuman's
frame is lgnprep's (+Y up, +Z front).

Posing: the fitted garment follows the body's skinning, with each vertex's bone weights
interpolated from its three base vertices by the same ``w1, w2, w3``.
"""

from pathlib import Path

import numpy as np

from lgnprep.errors import LgnprepError
from lgnprep.io.safety import quote, read_text, safe_component

AXES = {"x_scale": 0, "y_scale": 1, "z_scale": 2}


#: Vertices of the MakeHuman base mesh hm08, helpers included: every index must lie below it.
BASE_VERTICES = 19158


def _numbers(tokens, path, number, kind=float):
    try:
        return [kind(t) for t in tokens]
    except ValueError:
        raise LgnprepError(f"{path}: line {number}: {quote(' '.join(tokens))} is not a row of numbers") from None


def parse_mhclo(path):
    """Read a ``.mhclo`` file, validated: numbers where numbers belong, every base-mesh index in
    ``0..19157``, plain file and garment names (:func:`lgnprep.io.safety.safe_component`).

    Returns
    -------
    dict
        ``indices (V, 3) int64``, ``weights (V, 3) float64``, ``offsets (V, 3) float64``,
        ``scale_refs (3, 3) float64`` (rows x, y, z: vertex a, vertex b, reference length),
        ``obj_file`` and ``name`` (plain names), ``verts_line`` (the line of ``verts 0``).
    """
    path = Path(path)
    scale_refs = np.full((3, 3), np.nan)
    rows, reading, header, verts_line = [], False, {}, None
    for number, line in enumerate(read_text(path, ".mhclo file").splitlines(), start=1):
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        if reading:
            if len(tokens) == 9:
                rows.append(_numbers(tokens[:3], path, number, int) + _numbers(tokens[3:], path, number))
                continue
            if len(tokens) == 1 and tokens[0].lstrip("-").isdigit():
                # a single-index row: the vertex sits on one base vertex with no offset
                rows.append([int(tokens[0])] * 3 + [1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
                continue
            reading = False
        if tokens[0] in AXES and len(tokens) == 4:
            a, b = _numbers(tokens[1:3], path, number, int)
            (ref,) = _numbers(tokens[3:], path, number)
            if not (0 <= a < BASE_VERTICES and 0 <= b < BASE_VERTICES) or not ref > 0:
                raise LgnprepError(f"{path}: line {number}: {tokens[0]} {a} {b} {ref}: expected two base-mesh "
                                   f"vertices in 0..{BASE_VERTICES - 1} and a positive reference length")
            scale_refs[AXES[tokens[0]]] = [a, b, ref]
        elif tokens[0] == "verts":
            reading, verts_line = True, number
        elif tokens[0] in ("obj_file", "name", "basemesh") and len(tokens) > 1:
            header[tokens[0]] = tokens[1]
    if not rows:
        raise LgnprepError(f"{path}: no vertex rows after 'verts 0'")
    if np.isnan(scale_refs).any():
        raise LgnprepError(f"{path}: missing x_scale/y_scale/z_scale lines")
    if header.get("basemesh", "hm08") != "hm08":
        raise LgnprepError(f"{path}: fitted to base mesh {quote(header['basemesh'])}, expected hm08")
    table = np.array(rows, dtype=np.float64)
    indices = table[:, :3].astype(np.int64)
    bad = np.flatnonzero(((indices < 0) | (indices >= BASE_VERTICES)).any(axis=1))
    if len(bad):
        raise LgnprepError(f"{path}: vertex row {bad[0]} (after 'verts' on line {verts_line}) indexes base vertex "
                           f"{indices[bad[0]].tolist()}: expected 0..{BASE_VERTICES - 1}")
    if not np.isfinite(table).all():
        raise LgnprepError(f"{path}: NaN or infinite weights or offsets in the rows after line {verts_line}")
    return {
        "indices": indices,
        "weights": table[:, 3:6],
        "offsets": table[:, 6:9],
        "scale_refs": scale_refs,
        "obj_file": safe_component(header.get("obj_file", path.with_suffix(".obj").name), path, "obj_file"),
        "name": safe_component(header.get("name", path.stem), path, "name"),
        "verts_line": verts_line,
    }


def fit(binding, base_vertices):
    """Clothes vertices ``(V, 3)`` on base-mesh vertices ``(19158, 3)`` (metres, lgnprep frame)."""
    indices, weights = binding["indices"], binding["weights"]
    if indices.min() < 0 or indices.max() >= len(base_vertices):
        raise LgnprepError(
            f"mhclo indexes vertex {indices.max()}, the base mesh has {len(base_vertices)}"
        )
    refs = binding["scale_refs"]
    a, b = refs[:, 0].astype(np.int64), refs[:, 1].astype(np.int64)
    scale = np.abs(base_vertices[a, np.arange(3)] - base_vertices[b, np.arange(3)]) / refs[:, 2]
    return np.einsum("vk,vkd->vd", weights, base_vertices[indices]) + binding["offsets"] * scale


def obj_vertex_lines(path):
    """Positions ``(V, 3)`` of the ``v`` lines of an OBJ file, in file order."""
    rows = [line.split()[1:4] for line in read_text(path, ".obj file", 256 * 2**20).splitlines()
            if line.startswith("v ")]
    try:
        return np.array(rows, dtype=np.float64)
    except ValueError:
        raise LgnprepError(f"{path}: a 'v' line is not three numbers") from None
