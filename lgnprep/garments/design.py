"""Designed patterns (issue 40): flat panels drawn from the body's measurements, placed around
the making-pose body with their stitches closed, then draped and checked by the engine as every
cloth garment is (:func:`lgnprep.garments.cloth.finish_cloth`).

A pattern is a list of :class:`Panel` s, each a closed outline of named :class:`Edge` s (lines,
arcs, cubic Béziers, each sampled evenly at the cloth's edge length), and a list of stitches,
pairs of edges that are sewn together. A stitch's two edges are equal in length and sampled
alike, point for point, so that sewing them is welding their points (no ease or gather yet).

Skirts are the first category with programs (``garments synth --patterns designed``; the other
categories keep the shell, :mod:`lgnprep.garments.synth`):

* **straight**: a front and a back panel, each half the girth plus ease: the side seam a
  Bézier from the hip in to the waist (square to the waist line, as a hip curve is), below the
  hip straight, narrowing a little to the hem;
* **A-line**: each panel a sector of an annulus (a cone's development), its flare the widening
  of the hem beyond the hip, at least what the hip needs;
* **circle**: each panel a half annulus, the two a full circle.

Measurements come from the body (:class:`Measurements`): girth is the perimeter of the convex
hull of the body's cross-section at a height (a skirt spans both legs), the waist is the
``spine03`` joint's height, the hip the height of the largest girth above the crotch.

**Meshing.** Each outline is triangulated (manifold3d) and remeshed into even triangles of the
edge (pymeshlab's isotropic remeshing); the outline's points are kept exactly (checked), so the
stitches' points are mesh vertices.

**Placing and sewing.** Panels wrap around the body row by row: a row of the pattern (points at
one distance ``v`` down from the waist) is laid along the body's hull at some height, offset
outward by as much as the row is longer than the hull (a convex curve offset by ``d`` grows by
``2 pi d``), the front panel over the front half, the back over the back; the height falls by
what the offset does not take of ``v``, so that lengths down the panel are kept too. The side
seams of the two panels then fall on the same points, and are welded. Where a panel is a cone's
development (the A-line) this places it at rest; a circle skirt starts as a flat disc at the
waist and falls; a straight skirt's waist-to-hip shaping is wrapped as it comes. The drape does
the rest, holding the waist.
"""

from dataclasses import dataclass, field

import numpy as np

from lgnprep.errors import LgnprepError
from lgnprep.garments.synth import WAIST_ABOVE

#: Skirt shapes the program draws.
SKIRT_SHAPES = ("straight", "a_line", "circle")
#: The waist's ease over the body's hull (m of girth): it sits this far out all round, 2 pi x 8 mm.
WAIST_EASE = 2.0 * np.pi * 0.008
#: The placement's smallest offset from the body's hull (m): the cloth's contact radius and more.
MIN_GAP = 0.008
#: Dense polylines of a curve before it is sampled evenly.
_DENSE = 2000


@dataclass(frozen=True)
class Edge:
    """A named piece of a panel's outline: ``points`` ``(n + 1, 2)``, evenly spaced along the
    curve, from its first corner to its last."""

    name: str
    kind: str  # line, arc, bezier
    points: np.ndarray
    spec: dict = field(default_factory=dict)  # what draws it: its corners, centre and radius, control points

    @property
    def length(self):
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


@dataclass(frozen=True)
class Panel:
    """A flat piece of cloth: its outline, counter-clockwise, as edges each starting where the
    last ends; ``rows``: how its points are laid around the body (:func:`rows_of`)."""

    name: str
    edges: tuple
    rows: dict  # {"kind": "straight"} (rows are the lines y = -v) or {"kind": "sector", "r1", "theta"}
    side: str  # front or back

    @property
    def outline(self):
        """``(N, 2)``: the outline's points, each once."""
        return np.concatenate([edge.points[:-1] for edge in self.edges])

    def edge(self, name):
        return next(edge for edge in self.edges if edge.name == name)


@dataclass(frozen=True)
class Pattern:
    category: str
    panels: tuple
    stitches: tuple  # ((panel, edge), (panel, edge)): sewn, the second edge runs against the first
    design: dict  # the program's parameters and the measurements it used

    def panel(self, name):
        return next(panel for panel in self.panels if panel.name == name)

    def as_dict(self):
        """The readable pattern file (``pattern.json``): panels as outlines of named edges,
        stitches as pairs of edges, metres."""
        return {
            "units": "m",
            "category": self.category,
            "design": self.design,
            "panels": {panel.name: {"side": panel.side, "rows": panel.rows,
                                    "edges": [{"name": e.name, "kind": e.kind, **e.spec,
                                               "length_m": round(e.length, 6), "samples": len(e.points) - 1}
                                              for e in panel.edges]}
                       for panel in self.panels},
            "stitches": [[{"panel": a, "edge": ea}, {"panel": b, "edge": eb}] for (a, ea), (b, eb) in self.stitches],
        }


def _even(dense, spacing):
    """``dense`` ``(M, 2)`` resampled at even arc length into ``round(length / spacing)`` (at
    least 1) pieces; its ends kept."""
    steps = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    count = max(1, int(round(along[-1] / spacing)))
    at = np.linspace(0.0, along[-1], count + 1)
    return np.stack([np.interp(at, along, dense[:, k]) for k in range(2)], axis=1)


def line(name, start, end, spacing):
    start, end = np.asarray(start, np.float64), np.asarray(end, np.float64)
    dense = start + np.linspace(0.0, 1.0, _DENSE)[:, None] * (end - start)
    return Edge(name, "line", _even(dense, spacing), {"from": start.tolist(), "to": end.tolist()})


def arc(name, centre, radius, start_angle, end_angle, spacing):
    """An arc about ``centre``; angles from -Y (the direction straight down), counter-clockwise."""
    angle = np.linspace(start_angle, end_angle, _DENSE)
    dense = np.asarray(centre, np.float64) + radius * np.stack([np.sin(angle), -np.cos(angle)], axis=1)
    return Edge(name, "arc", _even(dense, spacing), {"centre": [float(c) for c in centre], "radius": float(radius),
                                                      "angles": [float(start_angle), float(end_angle)]})


def bezier(name, controls, spacing):
    """A cubic Bézier through its four ``controls``."""
    p = np.asarray(controls, np.float64)
    t = np.linspace(0.0, 1.0, _DENSE)[:, None]
    dense = (1 - t) ** 3 * p[0] + 3 * (1 - t) ** 2 * t * p[1] + 3 * (1 - t) * t ** 2 * p[2] + t ** 3 * p[3]
    return Edge(name, "bezier", _even(dense, spacing), {"controls": p.tolist()})


class Measurements:
    """What a pattern program reads off the making-pose body (metres, the body's frame): heights
    of the waist, hip, crotch, knee and ankle, and :meth:`hull` / :meth:`girth` at any height
    from the waist down."""

    def __init__(self, body, step=0.01):
        import trimesh
        from scipy.spatial import ConvexHull

        from lgnprep.garments.synth import Landmarks

        marks = Landmarks.from_body(body)
        self.waist_y = float(marks.waist_y)
        self.crotch_y = float(marks.crotch_y)
        self.knee_y = float(marks.knee[:, 1].mean())
        self.ankle_y = float(marks.ankle[:, 1].mean())
        self.floor_y = float(body.vertices[:, 1].min())
        mesh = trimesh.Trimesh(body.vertices, body.faces, process=False)
        self.heights = np.arange(self.waist_y + 0.1, self.ankle_y - step / 2, -step)
        self._hulls = []
        for y in self.heights:
            section = mesh.section(plane_origin=[0.0, y, 0.0], plane_normal=[0.0, 1.0, 0.0])
            points = np.asarray(section.vertices)[:, [0, 2]]
            self._hulls.append(points[ConvexHull(points).vertices])  # counter-clockwise in (x, z)
        self._girths = np.array([_perimeter(h) for h in self._hulls])
        above = (self.heights > self.crotch_y) & (self.heights < self.waist_y)
        self.hip_y = float(self.heights[above][np.argmax(self._girths[above])])

    def _index(self, y):
        return int(np.clip(np.round((self.heights[0] - y) / (self.heights[0] - self.heights[1])), 0,
                           len(self.heights) - 1))

    def hull(self, y):
        """``(K, 2)`` ``(x, z)``: the convex hull of the body's cross-section nearest height ``y``."""
        return self._hulls[self._index(y)]

    def girth(self, y):
        """The hull's perimeter at height ``y`` (linear between the measured heights)."""
        return float(np.interp(-y, -self.heights, self._girths))

    def as_dict(self):
        return {"waist_y": self.waist_y, "hip_y": self.hip_y, "crotch_y": self.crotch_y, "knee_y": self.knee_y,
                "ankle_y": self.ankle_y, "waist_girth": self.girth(self.waist_y), "hip_girth": self.girth(self.hip_y)}


def _perimeter(polygon):
    return float(np.linalg.norm(polygon - np.roll(polygon, -1, axis=0), axis=1).sum())


#: Simulated seconds a shape's drape may need (at 2 cm edges the circle skirt of seed 1 settled
#: at 3.8 s; within the library's 3 s seeds 1 and 2 were rejected, 96.1% and 94.7% at rest):
#: a batch holding one drapes up to this long (docs/garments.md).
SETTLE_SECONDS = {"circle": 5.0}


def sample_skirt(rng, shape=None, stratum=None):
    """Seeded style parameters of a skirt: ``shape`` (:data:`SKIRT_SHAPES`), hem height between
    the ankle and above the knee (``hem``: 0 at the ankle, 1 a fifth of the leg above the knee),
    ease at the hip (m of girth), the A-line's flare (hem girth over hip girth), where the waist sits.
    ``stratum`` ``(k, n)`` with ``n > 1``: the k-th of a library's n skirts takes the shapes in
    turn (``k`` mod 3), so that 3 or more show all three silhouettes; otherwise the shape is drawn."""
    if shape is None and stratum is not None and stratum[1] > 1:
        shape = SKIRT_SHAPES[int(stratum[0]) % len(SKIRT_SHAPES)]
    return {"shape": shape or str(rng.choice(SKIRT_SHAPES)), "hem": float(rng.uniform(0.05, 1.0)),
            "hip_ease": float(rng.uniform(0.03, 0.10)), "flare": float(rng.uniform(1.25, 1.8)),
            "waist_above": float(rng.uniform(*WAIST_ABOVE)), "taper": float(rng.uniform(0.0, 0.02))}


def skirt_pattern(measure, params, spacing):
    """The two panels of a skirt drawn from ``measure`` (:class:`Measurements`) and ``params``
    (:func:`sample_skirt`): a :class:`Pattern` whose front and back are alike, sewn at the sides."""
    shape = params["shape"]
    if shape not in SKIRT_SHAPES:
        raise LgnprepError(f"skirt shape {shape!r}: expected one of {', '.join(SKIRT_SHAPES)}")
    waist_y = measure.waist_y + params["waist_above"]
    hem_y = measure.ankle_y + 0.04 + params["hem"] * (measure.knee_y + 0.2 * (measure.knee_y - measure.ankle_y)
                                                     - measure.ankle_y - 0.04)
    length = waist_y - hem_y
    hip_drop = max(0.05, waist_y - measure.hip_y)
    if length <= hip_drop + 0.05:
        raise LgnprepError(f"skirt: a hem {length * 100:.0f} cm below the waist does not pass the hip")
    waist = (measure.girth(waist_y) + WAIST_EASE) / 2.0  # each panel's waist
    hip = (measure.girth(measure.hip_y) + params["hip_ease"]) / 2.0
    design = {"shape": shape, **params, "waist_y": waist_y, "hem_y": hem_y, "length": length, "panel_waist": waist,
              "panel_hip": hip, "measurements": measure.as_dict()}
    if shape == "straight":
        a, b, c = waist / 2.0, hip / 2.0, hip / 2.0 - params["taper"]
        hip_v = hip_drop

        def half(name, sign):  # the side seam, from hem to waist on the right (sign +1)
            if sign > 0:
                return (line(f"{name}_low", [c, -length], [b, -hip_v], spacing),
                        bezier(f"{name}_high", [[b, -hip_v], [b, -0.5 * hip_v], [a + 0.35 * (b - a), -0.35 * hip_v],
                                                [a, 0.0]], spacing))
            return (bezier(f"{name}_high", [[-a, 0.0], [-a - 0.35 * (b - a), -0.35 * hip_v], [-b, -0.5 * hip_v],
                                            [-b, -hip_v]], spacing),
                    line(f"{name}_low", [-b, -hip_v], [-c, -length], spacing))

        # one side edge each way, made of two curves: they are sewn as one (joined below)
        right = _joined("right", half("right", 1))
        left = _joined("left", half("left", -1))
        edges = (line("hem", [-c, -length], [c, -length], spacing), right,
                 line("waist", [a, 0.0], [-a, 0.0], spacing), left)
        rows = {"kind": "straight"}
    else:
        # a sector of an annulus: the waist an arc of radius r1, rows arcs about the apex (0, r1)
        if shape == "circle":
            theta = np.pi  # each panel half a circle
        else:
            hem_width = max(params["flare"] * hip, waist + (hip - waist) * length / hip_drop)
            theta = (hem_width - waist) / length
        r1 = waist / theta
        r2 = r1 + length
        apex = [0.0, r1]
        half_angle = theta / 2.0
        corner = lambda radius, angle: [radius * np.sin(angle), r1 - radius * np.cos(angle)]  # noqa: E731
        edges = (arc("hem", apex, r2, -half_angle, half_angle, spacing),
                 line("right", corner(r2, half_angle), corner(r1, half_angle), spacing),
                 arc("waist", apex, r1, half_angle, -half_angle, spacing),
                 line("left", corner(r1, -half_angle), corner(r2, -half_angle), spacing))
        rows = {"kind": "sector", "r1": float(r1), "theta": float(theta)}
        design["flare_angle_deg"] = float(np.degrees(np.arcsin(min(1.0, theta / np.pi))))
    panels = (Panel("front", edges, rows, "front"), Panel("back", edges, rows, "back"))
    stitches = ((("front", "right"), ("back", "left")), (("front", "left"), ("back", "right")))
    return Pattern("skirt", panels, stitches, design)


#: The categories that have pattern programs: their style draw and their program.
PROGRAMS = {"skirt": (sample_skirt, skirt_pattern)}


def design_parameters(category, rng, stratum=None):
    """The seeded style parameters of a designed garment of ``category`` (``stratum``: its place
    ``(k, n)`` among the library's garments of the category)."""
    return PROGRAMS[category][0](rng, stratum=stratum)


def designed_cut(body, measure, category, params, edge, name="garment"):
    """A designed garment ready to drape: a :class:`~lgnprep.garments.cloth.Cut` of its pattern
    (drawn by ``category``'s program from ``measure`` and ``params``), sewn round ``body``, its
    waist held, its readable pattern file as ``sewing``."""
    from lgnprep.garments.cloth import Cut, held_vertices

    pattern = PROGRAMS[category][1](measure, params, edge)
    sewn = sew(pattern, measure, edge, name)
    return Cut(sewn.vertices, sewn.faces, sewn.pattern, sewn.panels,
               held_vertices(sewn.vertices, sewn.faces, category), sewing=pattern.as_dict(),
               drape_seconds=SETTLE_SECONDS.get(params.get("shape"), 0.0))


def _joined(name, parts):
    """One edge of several curves laid end to end (a side seam that is curved, then straight)."""
    points = np.concatenate([parts[0].points] + [part.points[1:] for part in parts[1:]])
    return Edge(name, "+".join(part.kind for part in parts), points, {"parts": [{"kind": p.kind, **p.spec} for p in parts]})


def check_stitches(pattern, tolerance=1e-6):
    """Each stitch's two edges: equal in length (within ``tolerance`` m) and sampled alike."""
    for (a, ea), (b, eb) in pattern.stitches:
        first, second = pattern.panel(a).edge(ea), pattern.panel(b).edge(eb)
        if len(first.points) != len(second.points) or abs(first.length - second.length) > tolerance:
            raise LgnprepError(f"{pattern.category}: stitch {a}.{ea} - {b}.{eb}: {first.length * 100:.2f} cm in "
                               f"{len(first.points) - 1} pieces against {second.length * 100:.2f} cm in "
                               f"{len(second.points) - 1}")


def mesh_panel(panel, spacing, name="garment"):
    """``(vertices (V, 2), faces (F, 3), outline index (N,))``: the panel meshed flat in even
    triangles of ``spacing`` (manifold3d's triangulation of its outline, then pymeshlab's
    isotropic remeshing), counter-clockwise; its outline's points are vertices
    ``outline index``, exactly (refused otherwise)."""
    import manifold3d
    import pymeshlab
    from scipy.spatial import cKDTree

    outline = panel.outline
    triangles = np.asarray(manifold3d.triangulate([outline]), np.int64)
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(np.c_[outline, np.zeros(len(outline))], triangles.astype(np.int32)))
    meshes.meshing_isotropic_explicit_remeshing(targetlen=pymeshlab.PureValue(spacing), iterations=10, featuredeg=30)
    mesh = meshes.current_mesh()
    vertices = np.asarray(mesh.vertex_matrix(), np.float64)[:, :2]
    faces = np.asarray(mesh.face_matrix(), np.int64)
    distance, index = cKDTree(vertices).query(outline)
    if distance.max() > 1e-9 or len(np.unique(index)) != len(outline):
        raise LgnprepError(f"{name}: panel {panel.name}: the remesh moved its outline ({distance.max() * 1000:.2f} mm)")
    first, second = vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]]
    area = first[:, 0] * second[:, 1] - first[:, 1] * second[:, 0]
    if (area <= 0).all():
        faces = faces[:, ::-1].copy()
    elif (area <= 0).any():
        raise LgnprepError(f"{name}: panel {panel.name}: its flat mesh folds over ({int((area <= 0).sum())} faces)")
    return vertices, faces, index


def rows_of(panel, flat):
    """``(v, t)`` of flat points of ``panel``: ``v`` the distance down from the waist along the
    panel, ``t`` in [-1, 1] across its row (-1 its left edge, +1 its right)."""
    if panel.rows["kind"] == "sector":
        r1, theta = panel.rows["r1"], panel.rows["theta"]
        offset = flat - [0.0, r1]
        radius = np.linalg.norm(offset, axis=1)
        angle = np.arctan2(offset[:, 0], -offset[:, 1])
        return radius - r1, np.clip(angle / (theta / 2.0), -1.0, 1.0)
    # straight rows: the half width at each height, from the right edge
    right = panel.edge("right").points
    order = np.argsort(right[:, 1])
    half = np.interp(flat[:, 1], right[order, 1], right[order, 0])
    return -flat[:, 1], np.clip(flat[:, 0] / half, -1.0, 1.0)


def row_width(panel, v):
    """The length of the panel's row ``v`` below the waist (m)."""
    if panel.rows["kind"] == "sector":
        return panel.rows["theta"] * (panel.rows["r1"] + v)
    right = panel.edge("right").points
    order = np.argsort(right[:, 1])
    return 2.0 * np.interp(-v, right[order, 1], right[order, 0])


def _offset_curve(hull, distance, count=512):
    """``(count, 2)`` ``(x, z)``: the convex ``hull`` grown by ``distance``, resampled at even
    arc length from the front's middle (x = 0, z > 0) towards +X."""
    from scipy.spatial import ConvexHull

    circle = np.stack([np.cos(np.linspace(0, 2 * np.pi, 64, endpoint=False)),
                       np.sin(np.linspace(0, 2 * np.pi, 64, endpoint=False))], axis=1)
    points = (hull[:, None, :] + distance * circle[None]).reshape(-1, 2)
    ring = points[ConvexHull(points).vertices]  # counter-clockwise in (x, z): from +X towards +Z
    ring = ring[::-1]  # clockwise in (x, z): from +Z (the front) towards +X
    # start where the ring crosses x = 0 at its front
    closed = np.vstack([ring, ring[:1]])
    for k in range(len(ring)):
        x0, x1 = closed[k, 0], closed[k + 1, 0]
        if x0 <= 0.0 < x1 and closed[k, 1] + closed[k + 1, 1] > 0:
            s = -x0 / (x1 - x0)
            start = closed[k] + s * (closed[k + 1] - closed[k])
            ring = np.vstack([start, closed[k + 1:-1], closed[:k + 1]])
            break
    closed = np.vstack([ring, ring[:1]])
    steps = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    at = np.linspace(0.0, along[-1], count, endpoint=False)
    return np.stack([np.interp(at, along, closed[:, k]) for k in range(2)], axis=1)


def place_rows(pattern, measure, length, step=0.005):
    """The rows' 3-D curves: ``(v (R,), curves (R, C, 3))`` from the waist (``v = 0``) to
    ``length`` down the panels (module docstring: each row laid along the body's hull, offset by
    as much as it is longer, the height falling by what the offset does not take)."""
    front = pattern.panel("front")

    def offset_at(v, height):
        whole = 2.0 * row_width(front, v)  # front and back alike
        return max(MIN_GAP, (whole - measure.girth(height)) / (2.0 * np.pi))

    y = pattern.design["waist_y"]
    offset = offset_at(0.0, y)
    vs, curves = [], []
    for k, v in enumerate(np.arange(0.0, length + step, step)):
        if k:
            grown = float(np.clip(offset_at(v, y - 0.5 * step) - offset, -step, step))
            y -= np.sqrt(max(step ** 2 - grown ** 2, 0.0))
            offset += grown
        ring = _offset_curve(measure.hull(y), offset)
        vs.append(v)
        curves.append(np.stack([ring[:, 0], np.full(len(ring), y), ring[:, 1]], axis=1))
    return np.array(vs), np.array(curves)


def _on_rows(vs, curves, v, sigma):
    """3-D points at ``v`` down the panels and ``sigma`` (0 to 1) round the rows."""
    count = curves.shape[1]
    k = np.clip(np.searchsorted(vs, v) - 1, 0, len(vs) - 2)
    w = np.clip((v - vs[k]) / (vs[k + 1] - vs[k]), 0.0, 1.0)[:, None]
    position = (sigma % 1.0) * count
    j = np.floor(position).astype(np.int64) % count
    f = (position - np.floor(position))[:, None]

    def at(row):
        return (1 - f) * curves[row, j] + f * curves[row, (j + 1) % count]

    return (1 - w) * at(k) + w * at(k + 1)


@dataclass(frozen=True)
class Sewn:
    """A pattern meshed, placed round the body and sewn: the cloth's start."""

    vertices: np.ndarray  # (V, 3)
    faces: np.ndarray  # (F, 3)
    pattern: np.ndarray  # (F, 3, 2): each face's corners on its flat panel (panels laid side by side)
    panels: np.ndarray  # (F,) panel of each face
    stitched: int  # points welded


def sew(pattern, measure, spacing, name="garment"):
    """Mesh every panel (:func:`mesh_panel`), place it round the body (:func:`place_rows`) and
    weld its stitches: a :class:`Sewn`. Refused by name where a stitch's two points do not meet
    (more than a millimetre apart after the placement)."""
    check_stitches(pattern)
    meshed = {panel.name: mesh_panel(panel, spacing, name) for panel in pattern.panels}
    length = pattern.design["length"] + spacing
    vs, curves = place_rows(pattern, measure, length)
    vertices, faces, flat, labels, starts = [], [], [], [], {}
    shift = 0.0
    for number, panel in enumerate(pattern.panels):
        points, panel_faces, _ = meshed[panel.name]
        v, t = rows_of(panel, points)
        # the front's right (+1) and the back's left (-1) meet at +X, a quarter of the way round
        sigma = 0.25 * t if panel.side == "front" else 0.5 + 0.25 * t
        starts[panel.name] = sum(len(p) for p in vertices)
        vertices.append(_on_rows(vs, curves, v, sigma))
        faces.append(panel_faces + starts[panel.name])
        width = points[:, 0].max() - points[:, 0].min()
        flat.append(points[panel_faces] + [shift - points[:, 0].min(), 0.0])  # side by side, apart
        shift += width + 0.1
        labels.append(np.full(len(panel_faces), number, np.int64))
    vertices = np.concatenate(vertices)
    faces = np.concatenate(faces)
    # weld: the second edge's points onto the first's, point for point, in reverse
    target = np.arange(len(vertices))
    for (a, ea), (b, eb) in pattern.stitches:
        _, _, index_a = meshed[a]
        _, _, index_b = meshed[b]
        ia = starts[a] + index_a[_edge_slice(pattern.panel(a), ea)]
        ib = starts[b] + index_b[_edge_slice(pattern.panel(b), eb)][::-1]
        gap = np.linalg.norm(vertices[ia] - vertices[ib], axis=1).max()
        if gap > 0.001:
            raise LgnprepError(f"{name}: stitch {a}.{ea} - {b}.{eb}: its points lie {gap * 100:.1f} cm apart where "
                               "the panels are placed")
        target[ib] = ia
    while not np.array_equal(target, target[target]):
        target = target[target]
    faces = target[faces]
    used, inverse = np.unique(faces, return_inverse=True)
    return Sewn(vertices[used], inverse.reshape(faces.shape).astype(np.int64), np.concatenate(flat),
                np.concatenate(labels), int(len(vertices) - len(used)))


def _edge_slice(panel, edge_name):
    """Indices into ``panel.outline`` of the points of one edge, its corners included."""
    start = 0
    for edge in panel.edges:
        count = len(edge.points) - 1
        if edge.name == edge_name:
            return np.arange(start, start + count + 1) % len(panel.outline)
        start += count
    raise KeyError(edge_name)
