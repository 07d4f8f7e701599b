"""Repair and orientation of imported garment meshes: what real assets need before they are
garments (scans with holes and stray pieces, artist meshes with non-manifold edges, exports
turned inside out). Every step is counted; the counts go into the garment's metadata.

Repair, in order: duplicate faces dropped; non-manifold edges repaired by removing the faces
that make them non-manifold (vcglib through pymeshlab), non-manifold vertices split; pieces
smaller than ``PIECE_FRACTION`` of the garment's area dropped; orientation made coherent (faces
where it cannot be, a twisted collar, dropped);
holes filled — a boundary loop is an opening when a part of the body passes through it (the
lines of :func:`lgnprep.garments.place.skeleton`, the neck, arms, legs and torso, with the
garment roughly where it is worn), else it is a hole: filled by a fan from its centroid when at
most ``MAX_HOLE_SPAN`` across, kept (and named ``no part of the body``, a tear) when wider; a
mesh left with its category's loop count has no holes; ``expected_loops`` (``--expect-loops``)
instead keeps that many loops of largest span. Perimeter is not used: a scan's jagged rim makes
a 5 cm hole as long as a wrist. Unreferenced vertices dropped. A result that still does not
have its openings, one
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
#: A boundary loop no part of the body passes through is a hole; it is filled when at most this
#: wide (its span: the largest distance between two of its vertices), else refused.
MAX_HOLE_SPAN = 0.15
#: Winding-number grid for the orientation test, and the share of it that must be enclosed.
ORIENTATION_GRID = 24
ENCLOSED_MIN = 0.002


def face_areas(vertices, faces):
    """``(F,)`` each triangle's area."""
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


def repair_garment(vertices, faces, name="garment", expected_loops=None, skeleton=None, usual_loops=None,
                   piece_fraction=PIECE_FRACTION, max_hole_span=MAX_HOLE_SPAN):
    """Repair a garment mesh (module docstring). ``skeleton``: a function of the cleaned
    vertices giving ``{part: polyline (K, 3)}`` in their frame (:func:`lgnprep.garments.place.skeleton`):
    the loops a part passes through are the openings. ``expected_loops``, if given, overrides
    it: the loops of largest span are the openings. A mesh left with ``usual_loops`` loops (its
    category's count) has no holes: every loop is an opening. Returns ``(vertices, faces, report)``;
    ``report`` counts what each step changed. Raises :class:`LgnprepError` with the counts when
    the result is still not a one-piece, edge-manifold garment with its openings."""
    if expected_loops is None and skeleton is None:
        raise ValueError("repair_garment needs the expected loop count or the body's skeleton")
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
    faces, report["pieces"], report["pieces_dropped"] = _drop_pieces(vertices, faces, piece_fraction)
    report["small_pieces_dropped"] = len(report["pieces_dropped"])
    if mesh_topology(faces, len(vertices)).inconsistent_edges:
        # two ways to a coherent orientation; the one that drops fewer faces is kept: the
        # faces at the few flipped edges of a mostly coherent scan dropped as they are, or the
        # whole surface re-oriented from one face first (a flipped patch of an export)
        direct = _drop_conflicts(vertices, faces, reorient=False)
        oriented_v, oriented_f = _pymeshlab(vertices, faces, ["meshing_re_orient_faces_coherently"])
        reoriented = _drop_conflicts(oriented_v, oriented_f)
        if direct[2] <= reoriented[2] and not mesh_topology(direct[1], len(direct[0])).inconsistent_edges:
            vertices, faces, report["faces_dropped_at_orientation_conflicts"] = direct
        else:
            report["faces_reoriented_for_coherence"] = _reversed_faces(faces, oriented_f)
            vertices, faces, report["faces_dropped_at_orientation_conflicts"] = reoriented
    vertices, faces, _ = _compact(vertices, faces)
    parts = None if skeleton is None else skeleton(vertices)
    vertices, faces, report["openings"], report["holes"] = _fill_holes(
        vertices, faces, expected_loops, parts, max_hole_span, name, usual_loops)
    report["holes_filled"] = len(report["holes"])
    vertices, faces, report["unreferenced_vertices"] = _compact(vertices, faces)
    final = mesh_topology(faces, len(vertices))
    problems = []
    if final.boundary_loops != len(report["openings"]):
        problems.append(f"{final.boundary_loops} boundary loops (expected {len(report['openings'])})")
    if final.components != 1:
        problems.append(f"{final.components} pieces")
    if final.non_manifold_edges or final.inconsistent_edges:
        problems.append(f"{final.non_manifold_edges} non-manifold, {final.inconsistent_edges} flipped edges")
    if problems:
        raise LgnprepError(f"{name}: cannot be repaired into a garment: " + "; ".join(problems)
                           + f" after the repair ({_summary(report)})")
    report["boundary_loops"] = final.boundary_loops
    return vertices, faces, report


def _drop_pieces(vertices, faces, piece_fraction):
    """Faces without the pieces below ``piece_fraction`` of the area; the piece count; per dropped
    piece its area (cm^2) and its distance to what is kept (cm), largest first."""
    import scipy.spatial

    labels = face_components(faces)
    area = np.bincount(labels, weights=face_areas(vertices, faces))
    small = area < piece_fraction * area.sum()
    kept = faces[~small[labels]]
    dropped = []
    if small.any() and len(kept):
        tree = scipy.spatial.cKDTree(vertices[np.unique(kept)])
        for piece in np.flatnonzero(small)[np.argsort(-area[small])]:
            gap = tree.query(vertices[np.unique(faces[labels == piece])])[0].min()
            dropped.append({"area_cm2": round(float(area[piece]) * 1e4, 2), "distance_cm": round(float(gap) * 100, 2)})
    return kept, len(area), dropped


def _drop_conflicts(vertices, faces, rounds=3, reorient=True):
    """Where a surface cannot be oriented coherently (a twisted collar), drop the faces at the
    edges whose two faces still disagree and (``reorient``) orient again; the holes left are
    filled later. Returns ``(vertices, faces, faces dropped)``."""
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
        vertices, faces = _pymeshlab(vertices, faces[~drop], ["meshing_repair_non_manifold_vertices"]
                                     + (["meshing_re_orient_faces_coherently"] if reorient else []))
    return vertices, faces, dropped


def _reversed_faces(before, after):
    """Faces whose vertex cycle runs the other way in ``after`` (the same face rows)."""
    if len(before) != len(after):
        return abs(len(before) - len(after))
    same = np.zeros(len(before), dtype=bool)
    for shift in range(3):
        same |= (np.roll(before, shift, axis=1) == after).all(axis=1)
    return int(np.count_nonzero(~same))


def loop_span(vertices, half_edges):
    """The largest distance (m) between two vertices of a boundary loop: its size across."""
    import scipy.spatial

    points = vertices[half_edges[:, 0]]
    if len(points) > 3:
        try:
            points = points[scipy.spatial.ConvexHull(points).vertices]
        except scipy.spatial.QhullError:  # flat: every point is a candidate
            pass
    return float(np.linalg.norm(points[:, None] - points[None], axis=-1).max())


def loop_parts(vertices, half_edges, skeleton):
    """The names of the body parts whose polylines (``{name: [(K, 3), ...]}``, copies of a part
    swung about its joint) pass through a boundary loop: those with a share of passing copies at
    least half the largest share (a hanging arm's copies pass a hem too, but fewer than the
    legs'). The loop is spanned by its projection on its plane (the Newell normal through its
    centroid, so a jagged or wavy rim does not fold the spanning surface): each segment that
    crosses the plane counts, signed, the 2-D winding number of the projected loop about the
    crossing point; a non-zero total passes."""
    start, end = vertices[half_edges[:, 0]], vertices[half_edges[:, 1]]
    centre = start.mean(axis=0)
    normal = np.cross(start - centre, end - centre).sum(axis=0)
    normal /= np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)
    ring = np.stack([(start - centre) @ u, (start - centre) @ w], axis=1)
    ring_next = np.stack([(end - centre) @ u, (end - centre) @ w], axis=1)
    share = {part: np.mean([_passes(line, centre, normal, u, w, ring, ring_next) for line in lines])
             for part, lines in skeleton.items()}
    best = max(share.values())
    return [part for part, value in share.items() if value > 0 and value >= 0.5 * best]


def _passes(line, centre, normal, u, w, ring, ring_next):
    """Whether the polyline crosses the plane inside the projected loop (a non-zero sum)."""
    height = (line - centre) @ normal
    a, b = height[:-1], height[1:]
    crossing = a * b < 0
    if not crossing.any():
        return False
    t = a[crossing] / (a[crossing] - b[crossing])
    points = line[:-1][crossing] + t[:, None] * (line[1:][crossing] - line[:-1][crossing]) - centre
    flat = np.stack([points @ u, points @ w], axis=1)  # (C, 2)
    d0, d1 = ring[None] - flat[:, None], ring_next[None] - flat[:, None]  # (C, B, 2)
    angle = np.arctan2(d0[..., 0] * d1[..., 1] - d0[..., 1] * d1[..., 0], (d0 * d1).sum(axis=-1))
    winding = np.rint(angle.sum(axis=1) / (2 * np.pi))
    return bool((np.sign(b[crossing] - a[crossing]) * winding).sum() != 0)


def opening_name(parts):
    """``["left leg", "right leg"]`` -> ``"legs"``; several parts joined by ``" + "``."""
    parts = list(parts)
    if {"left leg", "right leg"} <= set(parts):
        parts = [p for p in parts if not p.endswith(" leg")] + ["legs"]
    return " + ".join(parts)


def _fill_holes(vertices, faces, expected_loops, skeleton, max_hole_span, name, expected_count=None):
    """The openings kept and the holes filled: ``(vertices, faces, openings, holes)``, each a list
    of ``{"part"?, "perimeter_cm", "span_cm"}``."""
    loops = [(half, perimeter, loop_span(vertices, half)) for half, perimeter in boundary_loops(vertices, faces)]
    if expected_loops is not None:
        by_span = sorted(range(len(loops)), key=lambda k: -loops[k][2])
        parts = {k: ("given" if k in by_span[:expected_loops] else None) for k in range(len(loops))}
    elif len(loops) == expected_count:  # as many loops as the garment has openings: nothing to fill
        parts = {k: opening_name(loop_parts(vertices, loops[k][0], skeleton)) or "no part of the body"
                 for k in range(len(loops))}
    else:  # wider than a hole: an opening, named or not (import_garment then checks the count)
        parts = {k: opening_name(loop_parts(vertices, loops[k][0], skeleton))
                 or (None if loops[k][2] <= max_hole_span else "no part of the body") for k in range(len(loops))}

    def record(k):
        half, perimeter, span = loops[k]
        return {**({"part": parts[k]} if parts[k] else {}), "perimeter_cm": round(perimeter * 100, 1),
                "span_cm": round(span * 100, 1)}

    openings = [record(k) for k in range(len(loops)) if parts[k]]
    holes = [k for k in range(len(loops)) if not parts[k]]
    too_wide = [k for k in holes if loops[k][2] > max_hole_span]
    if too_wide:
        kept = ", ".join(f"{o.get('part', '?')} ({o['span_cm']:.1f} cm across)" for o in openings)
        wide = ", ".join(f"{loops[k][2] * 100:.1f} cm across, centre at "
                         f"({', '.join(f'{x:.2f}' for x in vertices[loops[k][0][:, 0]].mean(axis=0))}) m"
                         for k in too_wide)
        raise LgnprepError(
            f"{name}: {len(loops)} boundary loops; openings: {kept or 'none'}; "
            f"{len(too_wide)} more no part of the body passes through, too wide to be filled as holes "
            f"({wide}; holes are filled up to {max_hole_span * 100:.0f} cm across): a tear, or an opening the body "
            "was not "
            "placed through; pass --expect-loops N if they are openings")
    for k in holes:
        vertices, faces = fill_hole(vertices, faces, loops[k][0])
    return vertices, faces, openings, [record(k) for k in holes]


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
