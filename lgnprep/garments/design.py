"""Designed patterns (issue 40): flat panels drawn from the body's measurements, placed around
the making-pose body with their stitches closed, then draped and checked by the engine as every
cloth garment is (:func:`lgnprep.garments.cloth.finish_cloth`).

A pattern is a list of :class:`Panel` s, each a closed outline of named :class:`Edge` s (lines,
arcs, cubic Béziers, each sampled evenly at the cloth's edge length), and a list of stitches,
pairs of edges that are sewn together. A stitch's two edges are equal in length and sampled
alike, point for point, so that sewing them is welding their points (no ease or gather yet).

Every category has a program (``garments.patterns: designed``, the default; ``shell`` cuts the
offset shell of :mod:`lgnprep.garments.synth` instead): skirts, pants (below, :func:`pant_pattern`), and tops, dresses and
coats (:mod:`lgnprep.garments.design_top`). Skirts:

* **straight**: a front and a back panel, each half the girth plus ease: the side seam a
  Bézier from the hip in to the waist (square to the waist line, as a hip curve is), below the
  hip straight, narrowing a little to the hem;
* **A-line**: each panel a sector of an annulus (a cone's development), its flare the widening
  of the hem beyond the hip, at least what the hip needs;
* **circle**: each panel a half annulus, the two a full circle.

Half the skirts (:data:`BAND_SHARE`) have a **waistband**: a straight band 3-5 cm high, front and
back, its top the waist's girth and ease, its bottom as long as the skirt's waist (which starts
that much lower), sewn to it and at the sides; its rows are placed first, then the skirt's.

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
#: A skirt's or a pant's waistband (a band sewn to its waist, its top at the waist's height): the
#: share of skirts and of pants drawn with one, and its height (m), drawn.
BAND_SHARE = 0.5
BAND_HEIGHTS = (0.03, 0.05)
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
    """``dense`` ``(M, 2)`` resampled at even arc length into ``round(length / spacing)`` pieces,
    and at least 1 and none longer than 1.3 spacings (a longer boundary edge would be split by the
    panel's remesh, and its new point not sewn); its ends kept."""
    length = float(np.linalg.norm(np.diff(dense, axis=0), axis=1).sum())
    return _resampled(dense, max(1, int(round(length / spacing)), int(np.ceil(length / (1.3 * spacing)))))


def _resampled(dense, count):
    """``dense`` ``(M, 2)`` resampled at even arc length into ``count`` pieces, its ends kept."""
    steps = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    at = np.linspace(0.0, along[-1], count + 1)
    return np.stack([np.interp(at, along, dense[:, k]) for k in range(2)], axis=1)


def _bezier_points(controls):
    """``(_DENSE, 2)`` points along the cubic Bézier of four ``controls``."""
    p = np.asarray(controls, np.float64)
    t = np.linspace(0.0, 1.0, _DENSE)[:, None]
    return (1 - t) ** 3 * p[0] + 3 * (1 - t) ** 2 * t * p[1] + 3 * (1 - t) * t ** 2 * p[2] + t ** 3 * p[3]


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
    return Edge(name, "bezier", _even(_bezier_points(controls), spacing),
                {"controls": np.asarray(controls, np.float64).tolist()})


class Measurements:
    """What a pattern program reads off the making-pose body (metres, the body's frame): heights
    of the waist, hip, crotch, knee and ankle, and :meth:`hull` / :meth:`girth` at any height
    from the waist down."""

    def __init__(self, body, step=0.01):
        import trimesh
        from scipy.spatial import ConvexHull

        from lgnprep.garments.synth import Landmarks

        marks = Landmarks.from_body(body)
        self.body = body
        self.waist_y = float(marks.waist_y)
        self.crotch_y = float(marks.crotch_y)
        self.knee_y = float(marks.knee[:, 1].mean())
        self.ankle_y = float(marks.ankle[:, 1].mean())
        self.floor_y = float(body.vertices[:, 1].min())
        mesh = trimesh.Trimesh(body.vertices, body.faces, process=False)
        self.heights = np.arange(self.waist_y + 0.1, self.ankle_y - step / 2, -step)
        self._hulls, self._sections = [], []
        for y in self.heights:
            section = mesh.section(plane_origin=[0.0, y, 0.0], plane_normal=[0.0, 1.0, 0.0])
            points = np.asarray(section.vertices)[:, [0, 2]]
            self._sections.append(points)
            self._hulls.append(points[ConvexHull(points).vertices])  # counter-clockwise in (x, z)
        self._leg_hulls = {}
        self.profile = _middle_profile(mesh)
        self.crotch_point = self.profile[np.argmin(self.profile[:, 1])]  # (z, y): the torso's lowest at x = 0
        self._girths = np.array([_perimeter(h) for h in self._hulls])
        above = (self.heights > self.crotch_y) & (self.heights < self.waist_y)
        self.hip_y = float(self.heights[above][np.argmax(self._girths[above])])

    @property
    def top(self):
        """A top's measurements of the same body (:class:`lgnprep.garments.design_top.TopMeasurements`), once."""
        if not hasattr(self, "_top"):
            from lgnprep.garments.design_top import TopMeasurements

            self._top = TopMeasurements(self.body)
        return self._top

    def _index(self, y):
        return int(np.clip(np.round((self.heights[0] - y) / (self.heights[0] - self.heights[1])), 0,
                           len(self.heights) - 1))

    def hull(self, y):
        """``(K, 2)`` ``(x, z)``: the convex hull of the body's cross-section nearest height ``y``."""
        return self._hulls[self._index(y)]

    def girth(self, y):
        """The hull's perimeter at height ``y`` (linear between the measured heights)."""
        return float(np.interp(-y, -self.heights, self._girths))

    def leg_hull(self, y):
        """``(K, 2)`` ``(x, z)``: the convex hull of the left leg's cross-section (the body's
        section at x > 0) nearest height ``y``, counter-clockwise."""
        from scipy.spatial import ConvexHull

        k = self._index(y)
        if k not in self._leg_hulls:
            points = self._sections[k]
            points = points[points[:, 0] > 0.0]
            if len(points) < 3 or np.ptp(points, axis=0).min() < 1e-6:
                raise LgnprepError(f"the body has no leg section at height {float(self.heights[k]):.3f} m")
            self._leg_hulls[k] = points[ConvexHull(points).vertices]
        return self._leg_hulls[k]

    def leg_girth(self, y):
        """The leg hull's perimeter nearest height ``y``."""
        return _perimeter(self.leg_hull(y))

    def rise_paths(self, waist_y, gap):
        """``(front, back)`` ``(n, 3)``: the body's middle (its section at x = 0) offset out by
        ``gap``, from the front and from the back at height ``waist_y`` down to the crotch."""
        profile = self.profile  # (z, y), closed, counter-clockwise in (z, y)
        tangent = np.roll(profile, -1, axis=0) - np.roll(profile, 1, axis=0)
        normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)  # outward for a counter-clockwise loop
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        out = profile + gap * normal
        low = int(np.argmin(profile[:, 1]))
        paths = []
        for direction in (1, -1):
            k, walk = low, [out[low]]
            while out[k, 1] < waist_y:
                k = (k + direction) % len(profile)
                walk.append(out[k])
                if len(walk) > len(profile):
                    raise LgnprepError("pant: the body's middle does not reach its waist")
            walk = np.array(walk[::-1])  # from the waist down
            above, below = walk[0], walk[1]
            s = (waist_y - below[1]) / (above[1] - below[1]) if above[1] != below[1] else 0.0
            walk[0] = below + s * (above - below)
            paths.append(np.c_[np.zeros(len(walk)), walk[:, 1], walk[:, 0]])
        front, back = sorted(paths, key=lambda path: -path[:, 2].mean())
        return front, back

    def as_dict(self):
        return {"waist_y": self.waist_y, "hip_y": self.hip_y, "crotch_y": self.crotch_y, "knee_y": self.knee_y,
                "ankle_y": self.ankle_y, "waist_girth": self.girth(self.waist_y), "hip_girth": self.girth(self.hip_y)}


def _middle_profile(mesh):
    """``(n, 2)`` ``(z, y)``: the body's section at x = 0 (its largest loop: the torso and head),
    counter-clockwise in (z, y)."""
    section = mesh.section(plane_origin=[0.0, 0.0, 0.0], plane_normal=[1.0, 0.0, 0.0])
    loops = [np.asarray(section.vertices)[entity.points][:, [2, 1]] for entity in section.entities]
    loop = max(loops, key=len)
    if np.allclose(loop[0], loop[-1]):
        loop = loop[:-1]
    area = 0.5 * np.sum(loop[:, 0] * np.roll(loop[:, 1], -1) - np.roll(loop[:, 0], -1) * loop[:, 1])
    return loop if area > 0 else loop[::-1]


def _perimeter(polygon):
    return float(np.linalg.norm(polygon - np.roll(polygon, -1, axis=0), axis=1).sum())


#: Simulated seconds a shape's drape may need (at 2 cm edges the circle skirt of seed 1 settled
#: at 3.8 s; within the library's 3 s seeds 1 and 2 were rejected, 96.1% and 94.7% at rest):
#: a batch holding one drapes up to this long (docs/garments.md).
SETTLE_SECONDS = {"circle": 5.0}


def sample_skirt(rng, shape=None, stratum=None):
    """Seeded style parameters of a skirt: ``shape`` (:data:`SKIRT_SHAPES`), hem height between
    the ankle and above the knee (``hem``: 0 at the ankle, 1 a fifth of the leg above the knee),
    ease at the hip (m of girth), the A-line's flare (hem girth over hip girth), where the waist sits,
    the waistband's height (``band_height``, 0: none; :data:`BAND_SHARE` of skirts have one).
    ``stratum`` ``(k, n)`` with ``n > 1``: the k-th of a library's n skirts takes the shapes in
    turn (``k`` mod 3), so that 3 or more show all three silhouettes; otherwise the shape is drawn."""
    if shape is None and stratum is not None and stratum[1] > 1:
        shape = SKIRT_SHAPES[int(stratum[0]) % len(SKIRT_SHAPES)]
    return {"shape": shape or str(rng.choice(SKIRT_SHAPES)), "hem": float(rng.uniform(0.05, 1.0)),
            "hip_ease": float(rng.uniform(0.03, 0.10)), "flare": float(rng.uniform(1.25, 1.8)),
            "waist_above": float(rng.uniform(*WAIST_ABOVE)), "taper": float(rng.uniform(0.0, 0.02)),
            # drawn last, so that a skirt's other draws are as they were
            "band_height": float(rng.uniform(*BAND_HEIGHTS)) if rng.uniform() < BAND_SHARE else 0.0}


def skirt_pattern(measure, params, spacing):
    """The two panels of a skirt drawn from ``measure`` (:class:`Measurements`) and ``params``
    (:func:`sample_skirt`): a :class:`Pattern` whose front and back are alike, sewn at the sides;
    with a waistband (``band_height`` > 0), two more: :func:`_banded`."""
    if params.get("band_height", 0.0) > 0.0 and not params.get("split_waist"):
        return _banded(measure, params, spacing)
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
    # each panel's waist (a dress's skirt: as long as its bodice's hem, ``panel_waist``)
    waist = params.get("panel_waist") or (measure.girth(waist_y) + WAIST_EASE) / 2.0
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
        waist_edges = (line("waist", [a, 0.0], [-a, 0.0], spacing),)
        if params.get("split_waist"):  # sewn to two bodice halves: the waist in two edges, right and left
            waist_edges = (line("waist_right", [a, 0.0], [0.0, 0.0], spacing),
                           line("waist_left", [0.0, 0.0], [-a, 0.0], spacing))
        edges = (line("hem", [-c, -length], [c, -length], spacing), right, *waist_edges, left)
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
        waist_edges = (arc("waist", apex, r1, half_angle, -half_angle, spacing),)
        if params.get("split_waist"):
            waist_edges = (arc("waist_right", apex, r1, half_angle, 0.0, spacing),
                           arc("waist_left", apex, r1, 0.0, -half_angle, spacing))
        edges = (arc("hem", apex, r2, -half_angle, half_angle, spacing),
                 line("right", corner(r2, half_angle), corner(r1, half_angle), spacing),
                 *waist_edges,
                 line("left", corner(r1, -half_angle), corner(r2, -half_angle), spacing))
        rows = {"kind": "sector", "r1": float(r1), "theta": float(theta)}
        design["flare_angle_deg"] = float(np.degrees(np.arcsin(min(1.0, theta / np.pi))))
    panels = (Panel("front", edges, rows, "front"), Panel("back", edges, rows, "back"))
    stitches = ((("front", "right"), ("back", "left")), (("front", "left"), ("back", "right")))
    return Pattern("skirt", panels, stitches, design)


def _banded(measure, params, spacing):
    """A skirt with a waistband: the skirt's panels (:func:`skirt_pattern`) start ``band_height``
    lower, and a straight band's front and back, their tops as long as the body's girth at the
    waist and its ease, their bottoms as the skirt's waist, are sewn to them and at the sides.
    The band's rows come first in the placement (:func:`place_rows`): the design's ``waist_y`` is
    the band's top, ``band_height`` where the skirt's rows start."""
    h = float(params["band_height"])
    skirt = skirt_pattern(measure, {**params, "band_height": 0.0, "waist_above": params["waist_above"] - h}, spacing)
    waist_y = skirt.design["waist_y"] + h
    top = (measure.girth(waist_y) + WAIST_EASE) / 4.0  # the band's half width at its top
    waist = skirt.panel("front").edge("waist")
    bottom = waist.length / 2.0
    hem = Edge("hem", "line", np.c_[np.linspace(-bottom, bottom, len(waist.points)), np.full(len(waist.points), -h)],
               {"from": [-bottom, -h], "to": [bottom, -h]})  # sampled as the skirt's waist, point for point
    edges = (hem, line("right", [bottom, -h], [top, 0.0], spacing),
             line("waist", [top, 0.0], [-top, 0.0], spacing), line("left", [-top, 0.0], [-bottom, -h], spacing))
    rows = {"kind": "straight"}
    band = (Panel("band_front", edges, rows, "front"), Panel("band_back", edges, rows, "back"))
    stitches = skirt.stitches + ((("band_front", "right"), ("band_back", "left")),
                                 (("band_front", "left"), ("band_back", "right")),
                                 (("band_front", "hem"), ("front", "waist")), (("band_back", "hem"), ("back", "waist")))
    design = {**skirt.design, "waist_y": waist_y, "waist_above": params["waist_above"], "band_height": h,
              "skirt_waist_y": skirt.design["waist_y"], "band_waist": 2.0 * top}
    return Pattern("skirt", skirt.panels + band, stitches, design)


def design_parameters(category, rng, stratum=None, variant=None):
    """The seeded style parameters of a designed garment of ``category`` (``stratum``: its place
    ``(k, n)`` among the library's garments of the category; ``variant``: a pant's length)."""
    if category in ("pant", "shirt", "dress", "coat"):
        return PROGRAMS[category][0](rng, variant, stratum=stratum)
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
               drape_seconds=SETTLE_SECONDS.get(params.get("shape") or (params.get("skirt") or {}).get("shape"), 0.0))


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
    meshes.meshing_isotropic_explicit_remeshing(targetlen=pymeshlab.PureValue(spacing), iterations=10, featuredeg=30,
                                                collapseflag=True)  # every flag: pymeshlab keeps the last call's
    mesh = meshes.current_mesh()
    vertices = np.asarray(mesh.vertex_matrix(), np.float64)[:, :2]
    faces = np.asarray(mesh.face_matrix(), np.int64)
    distance, index = cKDTree(vertices).query(outline)
    if distance.max() > 1e-9 or len(np.unique(index)) != len(outline):
        # a short edge by a sharp corner (a strap's shoulder seam) was collapsed: again, collapsing nothing
        meshes = pymeshlab.MeshSet()
        meshes.add_mesh(pymeshlab.Mesh(np.c_[outline, np.zeros(len(outline))], triangles.astype(np.int32)))
        meshes.meshing_isotropic_explicit_remeshing(targetlen=pymeshlab.PureValue(spacing), iterations=10,
                                                    featuredeg=30, collapseflag=False)
        mesh = meshes.current_mesh()
        vertices = np.asarray(mesh.vertex_matrix(), np.float64)[:, :2]
        faces = np.asarray(mesh.face_matrix(), np.int64)
        distance, index = cKDTree(vertices).query(outline)
    if distance.max() > 1e-9 or len(np.unique(index)) != len(outline):
        raise LgnprepError(f"{name}: panel {panel.name}: the remesh moved its outline ({distance.max() * 1000:.2f} mm)")
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, uses = np.unique(edges, axis=0, return_counts=True)
    if int((uses == 1).sum()) != len(outline):  # a point added on the outline would not be sewn
        raise LgnprepError(f"{name}: panel {panel.name}: the remesh split its outline "
                           f"({int((uses == 1).sum())} edges round it, {len(outline)} points)")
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


def _offset_curve(hull, distance, count=512, start="front"):
    """``(count, 2)`` ``(x, z)``: the convex ``hull`` grown by ``distance``, resampled at even
    arc length clockwise (from +Z towards +X), from the front's middle (x = 0, z > 0), or
    (``start="inner"``, a left leg's hull) from its inner side (where it crosses its centre's z
    at smaller x) towards the front."""
    from scipy.spatial import ConvexHull

    circle = np.stack([np.cos(np.linspace(0, 2 * np.pi, 64, endpoint=False)),
                       np.sin(np.linspace(0, 2 * np.pi, 64, endpoint=False))], axis=1)
    points = (hull[:, None, :] + distance * circle[None]).reshape(-1, 2)
    ring = points[ConvexHull(points).vertices]  # counter-clockwise in (x, z): from +X towards +Z
    ring = ring[::-1]  # clockwise in (x, z): from +Z (the front) towards +X
    # start where the ring crosses x = 0 at its front
    closed = np.vstack([ring, ring[:1]])
    if start == "inner":
        centre = hull.mean(axis=0)
        axis, level, across = 1, centre[1], lambda a, b: a[0] + b[0] < 2.0 * centre[0]  # noqa: E731
    else:
        axis, level, across = 0, 0.0, lambda a, b: a[1] + b[1] > 0  # noqa: E731
    for k in range(len(ring)):
        x0, x1 = closed[k, axis] - level, closed[k + 1, axis] - level
        if x0 <= 0.0 < x1 and across(closed[k], closed[k + 1]):
            s = -x0 / (x1 - x0)
            point = closed[k] + s * (closed[k + 1] - closed[k])
            ring = np.vstack([point, closed[k + 1:-1], closed[:k + 1]])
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
    band = pattern.design.get("band_height", 0.0)  # a waistband's (a dress's skirt has none)

    def offset_at(v, height):  # front and back alike; a waistband's rows first
        whole = 2.0 * (row_width(pattern.panel("band_front"), v) if v < band else row_width(front, v - band))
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
    widest_gap: float = 0.0  # m: the farthest a stitch's two points lay apart where placed
    set_off: int = 0  # vertices the placement left inside the body, set out of it


def sew(pattern, measure, spacing, name="garment"):
    """Mesh every panel (:func:`mesh_panel`), place it round the body (:data:`PLACERS`: a skirt's
    rows, :func:`place_rows`; a pant's, :func:`place_pant`) and weld its stitches: a
    :class:`Sewn`. A stitch's two edges meet where they are placed (refused by name where their
    points lie more than a millimetre apart), or, where :data:`PLACERS` allows it (a dress's waist
    seam, placed by two programs: up to 4 cm), meet half way; what a pant's or a top's placement
    leaves inside the body (the crotch's rows cut across between the legs) is set out of it, and
    counted."""
    check_stitches(pattern)
    meshed = {panel.name: mesh_panel(panel, spacing, name) for panel in pattern.panels}
    place, set_off_body, *meet = PLACERS[pattern.category]
    meet = meet[0] if meet else 0.0  # how far apart a stitch's points may be placed, then met half way
    positions = place(pattern, measure, {key: value[0] for key, value in meshed.items()}, spacing)
    vertices, faces, flat, labels, starts = [], [], [], [], {}
    shift = 0.0
    for number, panel in enumerate(pattern.panels):
        points, panel_faces, _ = meshed[panel.name]
        starts[panel.name] = sum(len(p) for p in vertices)
        vertices.append(positions[panel.name])
        faces.append(panel_faces + starts[panel.name])
        width = points[:, 0].max() - points[:, 0].min()
        flat.append(points[panel_faces] + [shift - points[:, 0].min(), 0.0])  # side by side, apart
        shift += width + 0.1
        labels.append(np.full(len(panel_faces), number, np.int64))
    vertices = np.concatenate(vertices)
    faces = np.concatenate(faces)
    # weld: the second edge's points onto the first's, point for point, in reverse
    target = np.arange(len(vertices))
    widest = 0.0
    for (a, ea), (b, eb) in pattern.stitches:
        _, _, index_a = meshed[a]
        _, _, index_b = meshed[b]
        ia = starts[a] + index_a[_edge_slice(pattern.panel(a), ea)]
        ib = starts[b] + index_b[_edge_slice(pattern.panel(b), eb)][::-1]
        gap = np.linalg.norm(vertices[ia] - vertices[ib], axis=1).max()
        if gap > max(0.001, meet):
            raise LgnprepError(f"{name}: stitch {a}.{ea} - {b}.{eb}: its points lie {gap * 100:.1f} cm apart where "
                               "the panels are placed")
        widest = max(widest, float(gap))
        if gap > 0.001:  # placed apart (a dress's waist seam): the two edges meet half way
            vertices[ia] = vertices[ib] = 0.5 * (vertices[ia] + vertices[ib])
        target[ib] = ia
    while not np.array_equal(target, target[target]):
        target = target[target]
    faces = target[faces]
    used, inverse = np.unique(faces, return_inverse=True)
    vertices, set_off = vertices[used], 0
    if set_off_body:  # the placement's shortcuts (the crotch's rows) out of the body
        from lgnprep.garments.cloth import clear_body

        vertices, set_off = clear_body(vertices, measure.body, 0.5 * MIN_GAP)
    return Sewn(vertices, inverse.reshape(faces.shape).astype(np.int64), np.concatenate(flat),
                np.concatenate(labels), int(len(target) - len(used)), widest, int(set_off))


def _edge_slice(panel, edge_name):
    """Indices into ``panel.outline`` of the points of one edge, its corners included."""
    start = 0
    for edge in panel.edges:
        count = len(edge.points) - 1
        if edge.name == edge_name:
            return np.arange(start, start + count + 1) % len(panel.outline)
        start += count
    raise KeyError(edge_name)


# --- pants ----------------------------------------------------------------------------------------

#: The hem of a long pant this far along the shin (knee to ankle), of a short one along the
#: inseam (the crotch seam to the knee): at least a quarter of it, so every body's shorts have legs.
PANT_LENGTHS = {"long": (0.94, 0.98), "short": (0.25, 0.95)}
#: Leg fits: the hem's ease over the leg's girth where it ends (m of girth).
PANT_FITS = {"slim": (0.05, 0.09), "straight": (0.11, 0.17), "wide": (0.22, 0.32)}
#: The shares of the crotch's extension (what the thigh needs beyond the hip's quarters) taken by
#: the front and the back panels: a back panel's crotch curve reaches further, round the seat.
EXTENSION_SHARE = {"front": 0.38, "back": 0.62}
#: A leg's every row holds at least this much more than the body's leg girth (m of girth):
#: the placement's smallest offset all round and 2 cm.
LEG_EASE = 2.0 * np.pi * MIN_GAP + 0.02
#: The pant panels: name, side, leg; those drawn mirrored (seen from behind, or the right leg).
PANT_PANELS = (("front_left", "front", "left"), ("back_left", "back", "left"),
               ("front_right", "front", "right"), ("back_right", "back", "right"))
_MIRRORED = {"back_left", "front_right"}
PANT_STITCHES = ((("front_left", "side"), ("back_left", "side")), (("front_left", "inseam"), ("back_left", "inseam")),
                 (("front_right", "side"), ("back_right", "side")), (("front_right", "inseam"), ("back_right", "inseam")),
                 (("front_left", "crotch"), ("front_right", "crotch")), (("back_left", "crotch"), ("back_right", "crotch")))


def sample_pant(rng, variant="long", stratum=None):
    """Seeded style parameters of a pant: ``variant`` long or short (its hem along the shin or
    the inseam, :data:`PANT_LENGTHS`), ``fit`` slim, straight or wide (the hem's ease,
    :data:`PANT_FITS`; a library's pants take the fits in turn by ``stratum``), ease at the hip
    and the thigh (m of girth), how far the crotch seam hangs below the body's crotch, where the
    waist sits, the waistband's height (``band_height``, 0: none; :data:`BAND_SHARE` of pants)."""
    variant = variant or "long"
    if variant not in PANT_LENGTHS:
        raise LgnprepError(f"pant variant {variant!r}: expected one of {', '.join(PANT_LENGTHS)}")
    fits = tuple(PANT_FITS)
    u = rng.uniform()
    fit = fits[int(stratum[0]) % len(fits)] if stratum is not None and stratum[1] > 1 else fits[min(2, int(3 * u))]
    return {"variant": variant, "fit": fit, "leg_fraction": float(rng.uniform(*PANT_LENGTHS[variant])),
            "hem_ease": float(rng.uniform(*PANT_FITS[fit])), "hip_ease": float(rng.uniform(0.04, 0.09)),
            "thigh_ease": float(rng.uniform(0.05, 0.10)), "crotch_drop": float(rng.uniform(0.015, 0.035)),
            "waist_above": float(rng.uniform(*WAIST_ABOVE)),
            # drawn last, so that a pant's other draws are as they were
            "band_height": float(rng.uniform(*BAND_HEIGHTS)) if rng.uniform() < BAND_SHARE else 0.0}


def _banded_pant(measure, params, spacing):
    """A pant with a waistband: the pant's panels (:func:`pant_pattern`) start ``band_height``
    lower, and each has a band above it (``band_`` and its name), its bottom the panel's waist
    point for point, its top a quarter of the girth at the waist and its ease, sewn to it, at the
    sides and at the centres. The design's ``waist_y`` is the band's top, ``pant_waist_y`` the
    pant's; the band's rows go on above the pant's (:func:`place_pant`)."""
    h = float(params["band_height"])
    pant = pant_pattern(measure, {**params, "band_height": 0.0, "waist_above": params["waist_above"] - h}, spacing)
    waist_y = pant.design["waist_y"] + h
    top = (measure.girth(waist_y) + WAIST_EASE) / 4.0
    bands, stitches = [], list(pant.stitches)
    for panel in pant.panels:
        waist = panel.edge("waist")
        w = waist.length
        mirrored = panel.rows["mirror"]
        hem = np.c_[np.linspace(0.0, w, len(waist.points)), np.zeros(len(waist.points))]
        specs = [("hem", hem), ("side", line("side", [w, 0.0], [top, h], spacing).points),
                 ("waist", line("waist", [top, h], [0.0, h], spacing).points),
                 ("centre", line("centre", [0.0, h], [0.0, 0.0], spacing).points)]
        if mirrored:  # as the panel is: mirrored in x, still counter-clockwise, from the hem
            specs = [(name, points[::-1] * [-1.0, 1.0]) for name, points in specs[::-1]]
            specs = specs[-1:] + specs[:-1]
        edges = tuple(Edge(name, "line", points, {"from": points[0].tolist(), "to": points[-1].tolist()})
                      for name, points in specs)
        bands.append(Panel(f"band_{panel.name}", edges, {"kind": "waistband", "leg": panel.rows["leg"],
                                                          "mirror": mirrored, "height": h}, panel.side))
        stitches.append(((f"band_{panel.name}", "hem"), (panel.name, "waist")))
    stitches += [(("band_front_left", "side"), ("band_back_left", "side")),
                 (("band_front_right", "side"), ("band_back_right", "side")),
                 (("band_front_left", "centre"), ("band_front_right", "centre")),
                 (("band_back_left", "centre"), ("band_back_right", "centre"))]
    design = {**pant.design, "waist_y": waist_y, "waist_above": params["waist_above"], "band_height": h,
              "pant_waist_y": pant.design["waist_y"], "band_waist": 4.0 * top}
    return Pattern("pant", pant.panels + tuple(bands), tuple(stitches), design)


def _curve(name, spec, spacing):
    kind, points = spec
    return line(name, *points, spacing) if kind == "line" else bezier(name, points, spacing)


def _pant_edges(d, spacing, mirrored):
    """A pant panel's edges, counter-clockwise, from its dimensions ``d`` (:func:`pant_pattern`):
    drawn as the left leg's front (the centre front at x = 0, the side seam towards +x, the
    crotch's extension towards -x: hem, side up, waist, crotch down, inseam down), or
    ``mirrored`` in x (the left leg's back seen from behind, the right leg's front)."""
    w, hip, hv, rise, e, length, side_hem, inner_hem = (d[k] for k in ("waist", "hip", "hip_v", "rise", "extension",
                                                                     "length", "side_hem", "inner_hem"))
    specs = [("hem", [("line", ([-inner_hem, -length], [side_hem, -length]))]),
             ("side", [("line", ([side_hem, -length], [hip, -hv])),
                       ("bezier", ([hip, -hv], *d["side_controls"], [w, 0.0]))]),
             ("waist", [("line", ([w, 0.0], [0.0, 0.0]))]),
             ("crotch", [(part["kind"], (part["from"], part["to"]) if part["kind"] == "line" else part["controls"])
                         for part in _crotch_curve(rise, e, spacing).spec["parts"]]),
             ("inseam", [("line", ([-e, -rise], [-inner_hem, -length]))])]
    if mirrored:
        flip = lambda spec: (spec[0], [[-x, y] for x, y in spec[1][::-1]])  # noqa: E731
        specs = [(name, [flip(part) for part in parts[::-1]]) for name, parts in specs[::-1]]
        specs = specs[-1:] + specs[:-1]  # from the hem
    edges = []
    for name, parts in specs:
        curves = [_curve(f"{name}_{k}", part, spacing) for k, part in enumerate(parts)]
        edges.append(curves[0] if len(curves) == 1 else _joined(name, curves))
    return tuple(Edge(name, edge.kind, edge.points, edge.spec) for (name, _), edge in zip(specs, edges))


def pant_pattern(measure, params, spacing):
    """The four panels of a pant drawn from ``measure`` (:class:`Measurements`) and ``params``
    (:func:`sample_pant`): for each leg a front and a back, sewn at the side seam and the inseam,
    the two fronts and the two backs at the crotch seam. Each panel's waist is a quarter of the
    waist's girth and ease, its hip a quarter of the seat's; the crotch's extensions (front and
    back) give the thigh its girth and ease where the leg starts, just below the crotch; the side
    seam and the inseam then run straight to the hem, each taking half its narrowing, no row
    holding less than the leg's girth and :data:`LEG_EASE`. With a waistband (``band_height`` > 0):
    :func:`_banded_pant`."""
    if params.get("band_height", 0.0) > 0.0:
        return _banded_pant(measure, params, spacing)
    variant = params.get("variant") or "long"
    waist_y = measure.waist_y + params["waist_above"]
    seam_y = measure.crotch_point[1] - params["crotch_drop"]  # where the crotch seam hangs
    if variant == "long":
        hem_y = measure.knee_y + params["leg_fraction"] * (measure.ankle_y - measure.knee_y)
    else:
        hem_y = seam_y + params["leg_fraction"] * (measure.knee_y - seam_y)
    rise, length = waist_y - seam_y, waist_y - hem_y
    if length < rise + 0.05:
        raise LgnprepError(f"pant: a hem {(seam_y - hem_y) * 100:.0f} cm below the crotch leaves no leg")
    seat = [y for y in measure.heights if seam_y < y < waist_y]
    if not seat:
        raise LgnprepError(f"pant: a rise of {rise * 100:.1f} cm from the waist to the crotch leaves no seat")
    seat_y = max(seat, key=measure.girth)
    hip_v = max(0.05, waist_y - seat_y)
    w = (measure.girth(waist_y) + WAIST_EASE) / 4.0
    hip = (measure.girth(seat_y) + params["hip_ease"]) / 4.0
    leg_top = [y for y in measure.heights if seam_y - 0.06 <= y <= seam_y]
    thigh = max(measure.leg_girth(y) for y in leg_top) + params["thigh_ease"]
    hem_total = measure.leg_girth(hem_y) + params["hem_ease"]
    rows = [y for y in measure.heights if hem_y <= y < seam_y]
    need = np.array([measure.leg_girth(y) + LEG_EASE for y in rows])
    v = waist_y - np.array(rows)
    along_side, along_inseam = (v - hip_v) / (length - hip_v), (v - rise) / (length - rise)
    # the crotch seam, front and back, at least as long as the body's middle from the front waist
    # down under the crotch and up to the back waist, offset by the placement's gap (about 2.5 cm
    # longer than on the skin, a tailor's crotch ease): the smallest extension (in the shares)
    # that gives it
    front_path, back_path = measure.rise_paths(waist_y, MIN_GAP)
    shortest = _shortest_extension(rise, _polyline_length(front_path) + _polyline_length(back_path), spacing)
    a = 0.0
    for _ in range(8):  # the side seam and the inseam each move in by a at the hem; the thigh's extension
        extension = max(0.04, shortest, thigh - 2.0 * (hip - a * (rise - hip_v) / (length - hip_v)))
        extensions = {side: EXTENSION_SHARE[side] * extension for side in EXTENSION_SHARE}
        a = (2.0 * hip + extension - hem_total) / 4.0
        a = min(a, float(np.min((2.0 * hip + extension - need) / (2.0 * along_side + 2.0 * along_inseam + 1e-9))))
    controls, misfit = _fit_side(measure, waist_y, w, hip, hip_v, params["hip_ease"])
    dims = {"waist": w, "hip": hip, "hip_v": hip_v, "rise": rise, "length": length, "side_hem": hip - a,
            "side_controls": controls}
    panels = []
    for name, side, leg in PANT_PANELS:
        e = extensions[side]
        edges = _pant_edges({**dims, "extension": e, "inner_hem": e - a}, spacing, name in _MIRRORED)
        panels.append(Panel(name, edges, {"kind": "band", "leg": leg, "mirror": name in _MIRRORED,
                                           "extension": float(e)}, side))
    design = {**params, "waist_y": waist_y, "hem_y": hem_y, "crotch_y": seam_y, "length": length, "rise": rise,
              "body_rise_front_m": _polyline_length(front_path), "body_rise_back_m": _polyline_length(back_path),
              "panel_waist": w, "panel_hip": hip, "seat_y": float(seat_y), "extension": float(extension),
              "hem_inset": float(a), "thigh_row": float(thigh), "side_misfit_m": misfit,
              "measurements": measure.as_dict()}
    pattern = Pattern("pant", tuple(panels), PANT_STITCHES, design)
    for panel in panels:
        design[f"{panel.name}_crotch_m"] = panel.edge("crotch").length
    return pattern


def _polyline_length(points):
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _crotch_curve(rise, extension, spacing):
    """A pant panel's crotch seam in its front layout (:func:`_pant_edges`), from the waist down."""
    bend = 0.45 * rise
    return _joined("crotch", (line("crotch_0", [0.0, 0.0], [0.0, -bend], spacing),
                              bezier("crotch_1", [[0.0, -bend], [0.0, -bend - 0.5 * (rise - bend)],
                                                  [-0.4 * extension, -rise + 0.12 * extension], [-extension, -rise]],
                                     spacing)))


def _shortest_extension(rise, length, spacing):
    """The crotch extension (front and back together, in :data:`EXTENSION_SHARE`) whose two
    seams (:func:`_crotch_curve`) are ``length`` long together (0 if the straight drops are long
    enough already; at most 40 cm)."""
    def total(extension):
        return sum(_crotch_curve(rise, share * extension, spacing).length for share in EXTENSION_SHARE.values())

    low, high = 0.0, 0.4
    if total(low) >= length:
        return 0.0
    for _ in range(30):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if total(middle) < length else (low, middle)
    return high


def _fit_side(measure, waist_y, waist, hip, hip_v, hip_ease, samples=24):
    """The inner controls of the side seam's Bézier from the hip ``(hip, -hip_v)`` up to the
    waist ``(waist, 0)`` (a pant panel's front layout), fitted (least squares) to a quarter of the
    body's girth and ease at each height between, the ease growing from the waist's to the hip's;
    the seam leaves the hip straight up. ``(controls, the largest misfit in m)``."""
    from scipy.optimize import least_squares

    v = np.linspace(0.0, hip_v, samples)
    ease = WAIST_EASE + (hip_ease - WAIST_EASE) * v / hip_v
    target = np.array([(measure.girth(waist_y - depth) + e) / 4.0 for depth, e in zip(v, ease)])
    t = np.linspace(0.0, 1.0, 400)[:, None]

    def curve(x):
        p = np.array([[hip, -hip_v], [hip, -hip_v + x[0]], [x[1], -x[2]], [waist, 0.0]])
        return (1 - t) ** 3 * p[0] + 3 * (1 - t) ** 2 * t * p[1] + 3 * (1 - t) * t ** 2 * p[2] + t ** 3 * p[3]

    def misfit(x):
        points = curve(x)
        return np.interp(-v, points[:, 1], points[:, 0]) - target if np.all(np.diff(points[:, 1]) > 0) \
            else np.full(samples, 1.0)

    start = [0.5 * hip_v, waist + 0.35 * (hip - waist), 0.35 * hip_v]
    lows, highs = [0.05 * hip_v, min(waist, hip) - 0.03, 0.02 * hip_v], [0.95 * hip_v, max(waist, hip) + 0.03, 0.95 * hip_v]
    best = least_squares(misfit, start, bounds=(lows, highs))
    x = best.x
    return [[hip, -hip_v + x[0]], [x[1], -x[2]]], float(np.abs(misfit(x)).max())


def _band_sides(panel):
    """The panel's crotch-side edge (crotch and inseam, top to bottom) and its side seam (top to
    bottom), as polylines in the left leg's front layout (mirrored panels mirrored back)."""
    sign = -1.0 if panel.rows["mirror"] else 1.0
    crotch, inseam, side = (panel.edge(name).points * [sign, 1.0] for name in ("crotch", "inseam", "side"))
    crotch = crotch if crotch[0, 1] > crotch[-1, 1] else crotch[::-1]
    inseam = inseam if inseam[0, 1] > inseam[-1, 1] else inseam[::-1]
    side = side if side[0, 1] > side[-1, 1] else side[::-1]
    return np.concatenate([crotch, inseam[1:]]), side, len(crotch)


def _across(polyline, v):
    """x of a top-to-bottom ``polyline`` at depth ``v`` below the waist (y = -v)."""
    return np.interp(v, -polyline[:, 1], polyline[:, 0])


def _open_ring(ring, start, closed=True):
    """A ring's points from index ``start`` on, once round (and back to the start: ``closed``)."""
    ring = np.vstack([ring[start:], ring[:start]])
    return np.vstack([ring, ring[:1]]) if closed else ring


def _at_fraction(polyline, fraction):
    """Points at arc-length ``fraction`` (0 to 1) along a polyline."""
    steps = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    at = np.clip(fraction, 0.0, 1.0) * along[-1]
    return np.stack([np.interp(at, along, polyline[:, k]) for k in range(polyline.shape[1])], axis=-1)


def place_pant(pattern, measure, points_of, step=0.005):
    """The 3-D start of every pant panel's flat points (``points_of``: panel name to ``(n, 2)``),
    laid row by row like a skirt's (:func:`place_rows`): a row at depth ``v`` below the waist lies
    at height ``waist - v``. Above the crotch seam a leg's front and back rows together run from
    the front crotch seam's point, across the body's hull at that height (half of it, offset out
    by as much as the rows are longer) to the back crotch seam's point; the crotch seams' points
    follow the body's middle (its section at x = 0, offset out) by their share of the seam's
    length, down to the crotch. Below it, the rows go round the leg's own hull, from the inseam by
    the front to the side seam and on by the back. Each row is split between front and back by
    their lengths. The right leg is the left's mirror image."""
    design = pattern.design
    waist_y, rise = design.get("pant_waist_y", design["waist_y"]), design["rise"]
    panels = {panel.name: panel for panel in pattern.panels}
    sides = {name: _band_sides(panel) for name, panel in panels.items() if not name.startswith("band_")}
    front_path, back_path = measure.rise_paths(waist_y, MIN_GAP)
    step = rise / max(1, round(rise / step))  # rows at the waist and at the crotch seam
    placed = {}
    for leg in ("left", "right"):
        front, back = panels[f"front_{leg}"], panels[f"back_{leg}"]
        (fc, fs, fn), (bc, bs, bn) = sides[front.name], sides[back.name]
        crotch_f, crotch_b = fc[:fn], bc[:bn]
        lengths_f = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(crotch_f, axis=0), axis=1))])
        lengths_b = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(crotch_b, axis=0), axis=1))])
        rows = {}

        def row(k):  # the k-th row: k steps below the crotch seam's row
            if k in rows:
                return rows[k]
            v = rise + k * step
            y = waist_y - v
            width_f = _across(fs, v) - _across(fc, v)
            width_b = _across(bs, v) - _across(bc, v)
            if v < -1e-9:  # a waistband's row, above the pant's waist: round the hull, middle to middle
                width_f, width_b = (_band_width(panels[f"band_{p.name}"], v) for p in (front, back))
                offset = max(MIN_GAP, (width_f + width_b - measure.girth(y) / 2.0) / np.pi)
                half = _half_ring(_offset_curve(measure.hull(y), offset))
                curve, heights = half, np.full(len(half), y)
            elif v <= rise + 1e-9:
                ext_f, ext_b = max(0.0, -_across(fc, v)), max(0.0, -_across(bc, v))
                offset = max(MIN_GAP, (width_f + width_b - ext_f - ext_b - measure.girth(y) / 2.0) / np.pi)
                half = _half_ring(_offset_curve(measure.hull(y), offset))
                p_f = _at_fraction(front_path, np.interp(v, -crotch_f[:, 1], lengths_f) / lengths_f[-1])
                p_b = _at_fraction(back_path, np.interp(v, -crotch_b[:, 1], lengths_b) / lengths_b[-1])
                curve = np.vstack([[p_f[[0, 2]]], half, [p_b[[0, 2]]]])
                heights = np.concatenate([[p_f[1]], np.full(len(half), y), [p_b[1]]])
            else:
                hull = measure.leg_hull(y)
                offset = max(MIN_GAP, (width_f + width_b - _perimeter(hull)) / (2.0 * np.pi))
                ring = _offset_curve(hull, offset, start="inner")
                curve = np.vstack([ring, ring[:1]])
                heights = np.full(len(curve), y)
            rows[k] = (np.c_[curve[:, 0], heights, curve[:, 1]], width_f / (width_f + width_b))
            return rows[k]

        for panel in [front, back] + [panels[f"band_{p.name}"] for p in (front, back) if f"band_{p.name}" in panels]:
            sign = -1.0 if panel.rows["mirror"] else 1.0
            flat = points_of[panel.name] * [sign, 1.0]
            out = np.zeros((len(flat), 3))
            for n, (x, y) in enumerate(flat):
                v = -y
                if panel.rows["kind"] == "waistband":  # from its centre (x = 0) to its side
                    inner, outer = 0.0, _band_width(panel, v)
                else:
                    inner, outer = _across(sides[panel.name][0], v), _across(sides[panel.name][1], v)
                u = np.clip((x - inner) / (outer - inner), 0.0, 1.0)
                place = (v - rise) / step
                k = int(np.floor(place + 1e-9))
                w = place - k
                for row_k, weight in ((k, 1.0 - w), (k + 1, w)):
                    if weight > 1e-9:
                        curve, share = row(row_k)
                        fraction = share * u if panel.side == "front" else 1.0 - (1.0 - share) * u
                        out[n] += weight * _at_fraction(curve, fraction)
            if leg == "right":
                out[:, 0] *= -1.0
            placed[panel.name] = out
    return placed


def _band_width(band, v):
    """A pant's waistband's width at ``v`` below the pant's waist (negative: above it), in the left
    front's layout: from its bottom's (the panel's waist) to its top's."""
    sign = -1.0 if band.rows["mirror"] else 1.0
    side = band.edge("side").points * [sign, 1.0]
    order = np.argsort(side[:, 1])
    return float(np.interp(-v, side[order, 1], side[order, 0]))


def _half_ring(ring):
    """The part of an :func:`_offset_curve` ring (from the front's middle towards +X) up to where
    it crosses x = 0 at the back, that crossing included."""
    for k in range(1, len(ring) - 1):
        if ring[k, 0] > 0.0 >= ring[k + 1, 0]:
            s = ring[k, 0] / (ring[k, 0] - ring[k + 1, 0])
            return np.vstack([ring[:k + 1], ring[k] + s * (ring[k + 1] - ring[k])])
    raise LgnprepError("pant: the body's hull does not cross its middle at the back")


def _place_skirt(pattern, measure, points_of, spacing):
    """A skirt panel's flat points on the rows of :func:`place_rows`: the front's right (+1) and
    the back's left (-1) meet at +X, a quarter of the way round."""
    band = pattern.design.get("band_height", 0.0)
    vs, curves = place_rows(pattern, measure, band + pattern.design["length"] + spacing)
    placed = {}
    for panel in pattern.panels:
        v, t = rows_of(panel, points_of[panel.name])
        if band and not panel.name.startswith("band_"):  # the skirt's rows start under the band
            v = v + band
        sigma = 0.25 * t if panel.side == "front" else 0.5 + 0.25 * t
        placed[panel.name] = _on_rows(vs, curves, v, sigma)
    return placed


def _sample_top(rng, variant=None, stratum=None):
    from lgnprep.garments.design_top import sample_top

    return sample_top(rng, variant, stratum)


def _top_pattern(measure, params, spacing):
    from lgnprep.garments.design_top import top_pattern

    return top_pattern(measure.top, params, spacing)


def _place_top(pattern, measure, points_of, spacing):
    from lgnprep.garments.design_top import place_top

    return place_top(pattern, measure.top, points_of)


def _sample_coat(rng, variant=None, stratum=None):
    from lgnprep.garments.design_top import sample_coat

    return sample_coat(rng, variant, stratum)


def _coat_pattern(measure, params, spacing):
    from lgnprep.garments.design_top import coat_pattern

    return coat_pattern(measure, params, spacing)


def _sample_dress(rng, variant=None, stratum=None):
    from lgnprep.garments.design_top import sample_dress

    return sample_dress(rng, variant, stratum)


def _dress_pattern(measure, params, spacing):
    from lgnprep.garments.design_top import dress_pattern

    return dress_pattern(measure, params, spacing)


def _place_dress(pattern, measure, points_of, spacing):
    from lgnprep.garments.design_top import place_dress

    return place_dress(pattern, measure, points_of, spacing)


#: The categories that have pattern programs: their style draw and their program (a shirt's in
#: :mod:`lgnprep.garments.design_top`).
PROGRAMS = {"skirt": (sample_skirt, skirt_pattern), "pant": (sample_pant, pant_pattern),
            "shirt": (_sample_top, _top_pattern), "dress": (_sample_dress, _dress_pattern),
            "coat": (_sample_coat, _coat_pattern)}
#: How each program's panels are placed round the body: (placer, whether what it leaves inside
#: the body is set out of it[, how far apart (m) a stitch's points may be placed, then met half way]).
PLACERS = {"skirt": (_place_skirt, False), "pant": (lambda p, m, pts, s: place_pant(p, m, pts), True),
           "shirt": (_place_top, True), "dress": (_place_dress, True, 0.04), "coat": (_place_top, True)}
