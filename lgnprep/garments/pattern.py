"""Sewing patterns of synthesized garments: panels cut along seam lines and laid flat.

A garment's cut (its category, lengths, looseness, flare, neckline: :func:`lgnprep.garments.synth
.sample_parameters`) gives a smooth shell around the making-pose body. That shell is cut along
the seams a tailor would sew (:func:`panel_labels`): the side seams (front from back), the
centre seams of skirts, pants and coats (left from right), the armholes (sleeves from the torso)
and the under- and over-arm seams of sleeves. Each panel is then laid flat by ARAP
parameterisation (libigl: least-squares conformal map, then as-rigid-as-possible), which keeps
every edge length as far as a flat piece of cloth allows: where a panel is not developable
(over the shoulders, the seat) the flat piece spreads the difference, as a dart would.

The flat panels are the cloth's rest state (:mod:`lgnprep.garments.drape`) and are stored per
face corner as ``pattern.npy``: ``(F, 3, 2) float64``, metres, each panel in its own plane
(docs/garments.md). :func:`edge_stretch` compares a 3-D garment against them.
"""

import igl
import numpy as np

from lgnprep.errors import LgnprepError
from lgnprep.garments.synth import ARMHOLE_DEPTH
from lgnprep.geometry.topology import face_components


#: Sleeve panels start this far (m) below a sleeveless armhole's depth under the shoulder.
ARMPIT_MARGIN = 0.05


def panel_labels(vertices, faces, category, marks, sleeved=True):
    """A panel id per face ``(F,) int64`` (0..P-1, each a connected piece of cloth).

    Parameters
    ----------
    vertices : (V, 3) float64
        The garment on the making-pose (T-pose) body.
    faces : (F, 3) int64
    category : str
    marks : lgnprep.garments.synth.Landmarks

    Notes
    -----
    Seams, by position on the T-pose body: sleeves are what lies beyond the shoulder joints
    (``|x|`` past the armhole) above the armpit (a loose torso below it is torso), split into
    an upper and an under panel by the arm's axis (``sleeved=False``: none, a sleeveless top);
    the torso (and a skirt) is split into front and back at the body's mid-depth; skirts,
    pants and coats also at ``x = 0`` (the centre seams). A label region in several pieces
    gives one panel per piece.
    """
    centres = vertices[faces].mean(axis=1)  # (F, 3)
    mid_z = float(np.mean([marks.hip[:, 2].mean(), marks.neck[2]]))
    label = np.zeros(len(faces), dtype=np.int64)
    label += 1 * (centres[:, 2] > mid_z)  # front / back
    if category in ("skirt", "pant", "coat"):
        label += 2 * (centres[:, 0] > 0)  # left / right (the centre seams)
    if category in ("shirt", "coat", "dress") and sleeved:
        armhole_x = np.abs(marks.shoulder[:, 0]).mean()
        upper_arm = np.linalg.norm(marks.elbow - marks.shoulder, axis=1).mean()
        armpit_y = marks.shoulder[:, 1].mean() - ARMHOLE_DEPTH * upper_arm - ARMPIT_MARGIN
        sleeve = (np.abs(centres[:, 0]) > armhole_x) & (centres[:, 1] > armpit_y)
        arm_y = np.interp(np.abs(centres[:, 0]), [armhole_x, np.abs(marks.wrist[:, 0]).mean()],
                          [marks.shoulder[:, 1].mean(), marks.wrist[:, 1].mean()])
        upper = centres[:, 1] > arm_y
        label = np.where(sleeve, 4 + 2 * (centres[:, 0] > 0) + upper, label)
    label = _absorb_slivers(faces, label)
    panels = _pieces(faces, label)
    for panel in range(panels.max() + 1):  # a panel around a hole is cut once more, at x = 0
        chosen = panels == panel
        sub_v, sub_f = _submesh(vertices, faces[chosen])
        if not _is_disc(sub_f, len(sub_v)):
            label[chosen] = label[chosen] + 16 * (1 + (centres[chosen, 0] > 0))
    return _pieces(faces, _absorb_slivers(faces, label))


#: A piece of a label region with fewer faces than this joins the neighbour it shares most
#: edges with (a seam line grazing the cloth cuts off slivers no tailor would sew).
MIN_PANEL_FACES = 40


def _pieces(faces, label):
    """One id per connected piece of each label region."""
    panels = np.full(len(faces), -1, dtype=np.int64)
    count = 0
    for value in np.unique(label):
        chosen = np.flatnonzero(label == value)
        pieces = face_components(faces[chosen])
        for piece in range(pieces.max() + 1):
            panels[chosen[pieces == piece]] = count
            count += 1
    return panels


def _face_neighbours(faces):
    """``(P, 2)`` pairs of faces sharing an edge."""
    edges = np.sort(np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1), axis=2)
    keys = edges.reshape(-1, 2)
    owner = np.repeat(np.arange(len(faces)), 3)
    order = np.lexsort((keys[:, 1], keys[:, 0]))
    keys, owner = keys[order], owner[order]
    same = np.flatnonzero((keys[1:] == keys[:-1]).all(axis=1))
    return np.stack([owner[same], owner[same + 1]], axis=1)


def _absorb_slivers(faces, label):
    """``label`` with every piece under :data:`MIN_PANEL_FACES` merged into a neighbour."""
    label = label.copy()
    pairs = _face_neighbours(faces)
    for _ in range(20):
        panels = _pieces(faces, label)
        sizes = np.bincount(panels)
        small = np.flatnonzero(sizes < MIN_PANEL_FACES)
        if not len(small) or len(sizes) == 1:
            return label
        piece = small[np.argmin(sizes[small])]
        a, b = panels[pairs[:, 0]], panels[pairs[:, 1]]
        across = np.concatenate([b[(a == piece) & (b != piece)], a[(b == piece) & (a != piece)]])
        if not len(across):
            return label
        target = np.bincount(across).argmax()
        label[panels == piece] = label[np.flatnonzero(panels == target)[0]]
    return label


def _submesh(vertices, faces):
    used = np.unique(faces)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[faces]


def _is_disc(faces, count):
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    unique = len(np.unique(edges, axis=0))
    return count - unique + len(faces) == 1 and len(np.unique(face_components(faces))) == 1


def flatten_panel(vertices, faces, name="panel"):
    """One panel laid flat: ``(V, 2) float64`` positions in metres (ARAP, from an LSCM start).

    Raises
    ------
    LgnprepError
        If the panel is not a disc (a tube or a piece with a hole cannot be laid flat uncut).
    """
    if not _is_disc(faces, len(vertices)):
        raise LgnprepError(f"{name}: a panel must be a disc to lie flat (this one has a hole or a handle)")
    boundary = np.asarray(igl.boundary_loop(faces), dtype=np.int64)
    # Tutte's embedding (the boundary on a circle, harmonic inside) is valid for any disc; ARAP
    # then restores the lengths from it (libigl's parameterisation recipe)
    circle = igl.map_vertices_to_circle(vertices, boundary)
    start = np.asarray(igl.harmonic(vertices, faces, boundary, circle, 1), dtype=np.float64)
    data = igl.ARAPData()
    data.max_iter = 100
    # one vertex held (the translation); scale and rotation are free, so the lengths decide
    held = boundary[:1]
    igl.arap_precomputation(vertices, faces, 2, held.astype(np.int32), data)
    flat = igl.arap_solve(start[held], data, start)
    ab, ac = flat[faces[:, 1]] - flat[faces[:, 0]], flat[faces[:, 2]] - flat[faces[:, 0]]
    areas = ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]
    if (areas < 0).sum() > len(areas) / 2:  # a mirrored layout: turn it over
        flat[:, 1] *= -1
    flat = flat @ _upright(flat, vertices)
    return np.asarray(flat - flat.min(axis=0), dtype=np.float64)


def _upright(flat, vertices):
    """The rotation ``(2, 2)`` that turns a flat panel so that its +v runs the way the garment
    rises (+Y) on the body, as a tailor lays a pattern piece (the grain line upright)."""
    centred = flat - flat.mean(axis=0)
    rise, *_ = np.linalg.lstsq(centred, vertices[:, 1] - vertices[:, 1].mean(), rcond=None)
    if np.linalg.norm(rise) < 1e-12:
        return np.eye(2)
    angle = np.arctan2(-rise[0], rise[1])  # the second column of the rotation is ``rise``, unit
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def flatten(vertices, faces, panels, name="garment"):
    """The flat pattern of a garment cut into ``panels``.

    Returns
    -------
    pattern : (F, 3, 2) float64
        Flat panel coordinates (metres) of each face corner; the panels are laid out in rows
        (as on a cutting table :data:`TABLE_WIDTH` wide), 5 cm apart.
    """
    pattern = np.zeros((len(faces), 3, 2))
    u = v = row_height = 0.0
    for panel in range(panels.max() + 1):
        chosen = np.flatnonzero(panels == panel)
        sub_v, sub_f = _submesh(vertices, faces[chosen])
        flat = flatten_panel(sub_v, sub_f, f"{name}: panel {panel}")
        width, height = flat.max(axis=0)
        if u > 0 and u + width > TABLE_WIDTH:
            u, v, row_height = 0.0, v - row_height - 0.05, 0.0
        pattern[chosen] = (flat + [u, v - height])[sub_f]
        u += width + 0.05
        row_height = max(row_height, height)
    return pattern


#: Width of the layout of a garment's panels in ``pattern.npy`` (m).
TABLE_WIDTH = 1.5


def edge_lengths(points):
    """``(F, 3)`` lengths of each face's edges (corner k to corner k+1) of ``(F, 3, D)`` corners."""
    return np.linalg.norm(points[:, [1, 2, 0]] - points, axis=2)


def edge_stretch(vertices, faces, pattern):
    """Each face edge's 3-D length over its pattern length: ``(F * 3,) float64``."""
    return (edge_lengths(vertices[faces]) / edge_lengths(pattern)).ravel()


def stretch_summary(vertices, faces, pattern):
    """``{"median", "p05", "p95", "max"}`` of :func:`edge_stretch` (each face edge's length over
    its pattern length)."""
    ratio = edge_stretch(vertices, faces, pattern)
    p05, median, p95 = np.percentile(ratio, [5, 50, 95])
    return {"median": float(median), "p05": float(p05), "p95": float(p95), "max": float(ratio.max())}


def rim_turning_deg(vertices, faces):
    """``(R,)`` degrees: at every rim vertex (on a boundary loop) the angle between the rim's
    edge into it and the edge out of it. A smooth rim of ``n`` even edges turns by about
    ``360 / n`` at each (a regular polygon: exactly); a sawtooth rim, cut along triangle edges,
    turns by tens of degrees back and forth."""
    from lgnprep.garments.repair import boundary_loops

    vertices = np.asarray(vertices, np.float64)
    angles = []
    for half_edges, _ in boundary_loops(vertices, np.asarray(faces, np.int64)):
        following = dict(zip(half_edges[:, 0].tolist(), half_edges[:, 1].tolist()))
        into = vertices[half_edges[:, 1]] - vertices[half_edges[:, 0]]
        out = vertices[[following[b] for b in half_edges[:, 1].tolist()]] - vertices[half_edges[:, 1]]
        cosine = np.einsum("ij,ij->i", into, out) / np.maximum(
            np.linalg.norm(into, axis=1) * np.linalg.norm(out, axis=1), 1e-300)
        angles.append(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))
    return np.concatenate(angles) if angles else np.zeros(0)


def flat_rim_turning_deg(pattern):
    """:func:`rim_turning_deg` of the flat panels of ``pattern`` ``(F, 3, 2)``: the outlines as
    cut, without the drape's folds (a panel's corners turn by their angle; a curve sampled
    evenly by its edge over its radius; a cut along triangle edges by tens of degrees)."""
    from lgnprep.garments.engine import panel_points

    points, indices = panel_points(np.asarray(pattern, np.float64))
    return rim_turning_deg(np.c_[points, np.zeros(len(points))], indices.reshape(-1, 3))
