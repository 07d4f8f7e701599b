"""Repair and orientation of imported garment meshes: what real assets need before they are
garments (scans with holes and stray pieces, artist meshes with non-manifold edges, exports
turned inside out). Every step is counted; the counts go into the garment's metadata.

Repair, in order: duplicate faces dropped; non-manifold edges repaired by removing the faces
that make them non-manifold (vcglib through pymeshlab), non-manifold vertices split; pieces
smaller than ``PIECE_FRACTION`` of the garment's area dropped; orientation made coherent (faces
where it cannot be, a twisted collar, dropped);
holes filled — the ``expected`` longest boundary loops are the garment's openings, any other
loop shorter than ``HOLE_FRACTION`` of the shortest opening is filled (a fan from its centroid);
unreferenced vertices dropped. A result that still does not have the expected openings, one
piece and manifold edges is refused with its counts.

Orientation: a garment's faces must point out of it, so that its generalized winding number is
about +1 inside (SPEC.md). Winding numbers on a grid over the garment decide: if more of the
volume has W < -1/2 than W > 1/2 the garment is inside out and its faces are flipped; if
neither holds anywhere it encloses nothing and cannot be decided (refused).
"""

import numpy as np

from lgnprep.errors import LgnprepError
from lgnprep.geometry.topology import edge_incidence, face_components, mesh_topology
from lgnprep.geometry.winding import winding_number

#: Pieces below this fraction of the garment's area are dropped (scan debris).
PIECE_FRACTION = 0.01
#: Boundary loops shorter than this fraction of the shortest opening are holes, filled.
HOLE_FRACTION = 0.5
#: Winding-number grid for the orientation test, and the share of it that must be enclosed.
ORIENTATION_GRID = 24
ENCLOSED_MIN = 0.002


def _areas(vertices, faces):
    tri = vertices[faces]
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def _compact(vertices, faces):
    used = np.unique(faces)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[faces], len(vertices) - len(used)


def _pymeshlab(vertices, faces, steps):
    """Apply pymeshlab filters ``steps`` (names) in order; returns the new arrays."""
    import pymeshlab

    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int32)))
    for step in steps:
        meshes.apply_filter(step)
    mesh = meshes.current_mesh()
    return np.asarray(mesh.vertex_matrix(), np.float64), np.asarray(mesh.face_matrix(), np.int64)


def boundary_loops(vertices, faces):
    """Boundary loops: ``[(half-edges (B, 2) int64 as their faces run them, perimeter m), ...]``."""
    import scipy.sparse
    import scipy.sparse.csgraph

    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    edges, count, _ = edge_incidence(faces)
    stride = len(vertices) + 1
    boundary_keys = edges[count == 1][:, 0] * stride + edges[count == 1][:, 1]
    keys = np.sort(directed, axis=1)
    half = directed[np.isin(keys[:, 0] * stride + keys[:, 1], boundary_keys)]
    if not len(half):
        return []
    graph = scipy.sparse.coo_matrix((np.ones(len(half)), (half[:, 0], half[:, 1])), shape=(len(vertices),) * 2)
    _, label = scipy.sparse.csgraph.connected_components(graph, directed=False)
    loops = []
    for value in np.unique(label[half[:, 0]]):
        part = half[label[half[:, 0]] == value]
        loops.append((part, float(np.linalg.norm(vertices[part[:, 0]] - vertices[part[:, 1]], axis=1).sum())))
    return sorted(loops, key=lambda loop: -loop[1])


def fill_hole(vertices, faces, half_edges):
    """Close one boundary loop with a fan from a new vertex at its centroid (outward as its faces)."""
    centre = len(vertices)
    vertices = np.concatenate([vertices, vertices[half_edges[:, 0]].mean(axis=0)[None]])
    fan = np.stack([half_edges[:, 1], half_edges[:, 0], np.full(len(half_edges), centre)], axis=1)
    return vertices, np.concatenate([faces, fan])


def repair_garment(vertices, faces, expected_loops, name="garment", piece_fraction=PIECE_FRACTION,
                   hole_fraction=HOLE_FRACTION):
    """Repair a garment mesh (module docstring). Returns ``(vertices, faces, report)``;
    ``report`` counts what each step changed. Raises :class:`LgnprepError` with the counts when
    the result is still not a one-piece, edge-manifold garment with ``expected_loops`` openings."""
    vertices = np.asarray(vertices, np.float64)
    faces = np.asarray(faces, np.int64)
    report = {}
    _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    report["duplicate_faces"] = len(faces) - len(first)
    faces = faces[np.sort(first)]
    start = mesh_topology(faces, len(vertices))
    report["non_manifold_edges"] = start.non_manifold_edges
    if start.non_manifold_edges:
        n_faces = len(faces)
        vertices, faces = _pymeshlab(vertices, faces, ["meshing_repair_non_manifold_edges"])
        report["faces_removed_at_non_manifold_edges"] = n_faces - len(faces)
    n_vertices = len(vertices)
    vertices, faces = _pymeshlab(vertices, faces, ["meshing_repair_non_manifold_vertices"])
    report["non_manifold_vertices_split"] = len(vertices) - n_vertices
    labels = face_components(faces)
    area = np.bincount(labels, weights=_areas(vertices, faces))
    small = area < piece_fraction * area.sum()
    report["pieces"] = len(area)
    report["small_pieces_dropped"] = int(small.sum())
    report["faces_in_small_pieces"] = int(small[labels].sum())
    faces = faces[~small[labels]]
    if mesh_topology(faces, len(vertices)).inconsistent_edges:
        before = faces
        vertices, faces = _pymeshlab(vertices, faces, ["meshing_re_orient_faces_coherently"])
        report["faces_reoriented_for_coherence"] = _reversed_faces(before, faces)
        vertices, faces, report["faces_dropped_at_orientation_conflicts"] = _drop_conflicts(vertices, faces)
    vertices, faces, report["holes_filled"], report["hole_perimeters_m"] = _fill_holes(
        vertices, faces, expected_loops, hole_fraction, name)
    vertices, faces, report["unreferenced_vertices"] = _compact(vertices, faces)
    final = mesh_topology(faces, len(vertices))
    problems = []
    if final.boundary_loops != expected_loops:
        problems.append(f"{final.boundary_loops} boundary loops (expected {expected_loops})")
    if final.components != 1:
        problems.append(f"{final.components} pieces")
    if final.non_manifold_edges or final.inconsistent_edges:
        problems.append(f"{final.non_manifold_edges} non-manifold, {final.inconsistent_edges} flipped edges")
    if problems:
        raise LgnprepError(f"{name}: cannot be repaired into a garment: " + "; ".join(problems)
                           + f" after the repair ({_summary(report)})")
    report["boundary_loops"] = final.boundary_loops
    return vertices, faces, report


def _drop_conflicts(vertices, faces, rounds=3):
    """Where a surface cannot be oriented coherently (a twisted collar), drop the faces at the
    edges whose two faces still disagree and orient again; the holes left are filled later."""
    dropped = 0
    for _ in range(rounds):
        edges, count, direction = edge_incidence(faces)
        conflict = edges[(count == 2) & (direction != 0)]
        if not len(conflict):
            break
        stride = len(vertices) + 1
        sides = np.sort(faces[:, [[0, 1], [1, 2], [2, 0]]], axis=2)  # (F, 3, 2)
        drop = np.isin(sides[..., 0] * stride + sides[..., 1], conflict[:, 0] * stride + conflict[:, 1]).any(axis=1)
        dropped += int(drop.sum())
        vertices, faces = _pymeshlab(vertices, faces[~drop], ["meshing_repair_non_manifold_vertices",
                                                              "meshing_re_orient_faces_coherently"])
    return vertices, faces, dropped


def _reversed_faces(before, after):
    """Faces whose vertex cycle runs the other way in ``after`` (the same face rows)."""
    if len(before) != len(after):
        return abs(len(before) - len(after))
    same = np.zeros(len(before), dtype=bool)
    for shift in range(3):
        same |= (np.roll(before, shift, axis=1) == after).all(axis=1)
    return int(np.count_nonzero(~same))


def _fill_holes(vertices, faces, expected_loops, hole_fraction, name):
    loops = boundary_loops(vertices, faces)
    openings, rest = loops[:expected_loops], loops[expected_loops:]
    if not rest:
        return vertices, faces, 0, []
    limit = hole_fraction * min(perimeter for _, perimeter in openings)
    too_large = [perimeter for _, perimeter in rest if perimeter > limit]
    if too_large:
        perimeters = ", ".join(f"{perimeter * 100:.1f}" for _, perimeter in loops)
        raise LgnprepError(
            f"{name}: {len(loops)} boundary loops (perimeters {perimeters} cm), a garment of this kind has "
            f"{expected_loops}: beyond the {expected_loops} longest, {len(too_large)} are too long to be holes "
            f"(holes are filled below {limit * 100:.1f} cm, half the shortest opening kept); pass --expect-loops N "
            "if they are openings")
    for half_edges, _ in rest:
        vertices, faces = fill_hole(vertices, faces, half_edges)
    return vertices, faces, len(rest), [round(perimeter, 4) for _, perimeter in rest]


def _summary(report):
    return ", ".join(f"{key.replace('_', ' ')} {value}" for key, value in report.items()
                     if value and not isinstance(value, list))


def orientation(vertices, faces, name="garment"):
    """+1 if the faces point out of the garment, -1 if it is inside out (module docstring)."""
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    axes = [np.linspace(low[k], high[k], ORIENTATION_GRID) for k in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    w = winding_number(vertices, faces, grid)
    inside, inverted = np.mean(w > 0.5), np.mean(w < -0.5)
    if max(inside, inverted) < ENCLOSED_MIN:
        raise LgnprepError(f"{name}: its orientation cannot be decided: the winding number is near 0 everywhere "
                           "(it encloses no volume; expected a garment around a body)")
    return 1 if inside >= inverted else -1
