"""Designed tops (issue 40): a shirt's bodice and sleeves drawn from the body's measurements in
the making pose (the T-pose), placed round it and sewn (:mod:`lgnprep.garments.design`).

**Panels.** Each half of the front and of the back is a panel (a centre-front seam, as a shirt's
button stand has, and a centre-back seam): hem, side seam, armhole, shoulder seam, neckline and
centre line; a sleeve is one panel sewn along the underarm, its cap two curves that rise from
the underarm to a crown at the top of the arm (a set-in sleeve's cap, drawn for an arm 15-25
degrees below the level: :data:`CAP_ANGLES_DEG`), each as long as its armhole. Half the long
sleeves end in a cuff (:data:`CUFF_SHARE`): a band 4-7 cm high, as long round as the sleeve's end,
sewn to it and along its own underarm, the sleeve that much shorter. A sleeveless top's straps
end 0-6 mm in from the arm's root (:data:`STRAP_INSET`), their armholes falling from the shoulder.

**Measurements** (:class:`TopMeasurements`): the arm's root is the plane ``x = ARM_CUT`` times
the shoulder joint's; the body's horizontal sections are clipped there (the arms left out), and
a row's lengths are read off their convex hulls: from the centre front round to the side (or,
between the armpit and the top of the arm's root, to the root's front; above it, to the ridge
of the shoulder), and from there round the back to the centre back. The armpit and the top of
the arm's root are the lowest and highest points of the body's section in the root's plane; the
neck's side point is the neck's half width at the ``neck01`` joint's height.

**Drawing.** Each row of a bodice panel is as long as the body's at its height, and a quarter of
the ease: the side seam straight (loose) or through the girths at the armpit, the waist and the
hem (fitted), the same for front and back; the armhole a Bézier fitted to the rows between the
armpit and the shoulder; the shoulder seam a line to the neck's side point, as long at the back as
at the front; the neckline a Bézier down to the centre. The sleeve's cap is as long as the two
armholes together (its crown's rise makes the sleeve a little narrower than that), and the
sleeve narrows to its cuff, no row past 6 cm from its root below the
arm's girth and ease.

**Placing.** A bodice row at depth ``v`` below the neck's side point lies at that height, along
the clipped section's hull offset out by as much as the rows are longer; its flat length from
the centre line maps by its share onto the half hull (a neckline's row starts partway). The
sleeve's rows lie round the arm, in planes across its bones (the upper arm's, then the
forearm's, turned smoothly at the elbow), from the underarm by the front (a cuff's on the loops
past the sleeve's end); its cap row is the
armholes' placed points themselves, so that every stitch's two edges meet where they are placed.
The crown's rise is taken up evenly between the cap and the cuff (the level arm needs less at
the top than an arm that comes down): the top of the sleeve starts gathered, and the drape
lets it out.

**Dresses** (:func:`dress_pattern`): such a bodice ending at a waist seam (where a skirt's waist
sits), sewn to a skirt's two panels (:func:`lgnprep.garments.design.skirt_pattern`), each
panel's waist in two halves as long as the bodice halves' hems; placed as a top and as a skirt,
the waist seam's two sides meeting half way. **Coats** (:func:`coat_pattern`): a top's panels,
open at the front (the fronts not sewn at the centre, their edges short of it), longer and looser.
"""

import numpy as np

from lgnprep.errors import LgnprepError
from lgnprep.garments.design import (MIN_GAP, Edge, Panel, Pattern, _at_fraction, _joined, _offset_curve,
                                     _bezier_points, _perimeter, _polyline_length, _resampled, bezier, line)
from lgnprep.garments.synth import LONG_SLEEVE_FRACTION

#: The arm's root: the plane x = ARM_CUT x the shoulder joint's x (in the T-pose, where the
#: body's sections leave the torso for the arm).
ARM_CUT = 0.9
#: Sleeve lengths: a short sleeve this far along the upper arm (its root to the elbow), a long one
#: this far along the forearm past the elbow (the cuff 1-2 cm short of the wrist, as the shells').
SLEEVE_LENGTHS = {"short": (0.3, 0.8), "long": LONG_SLEEVE_FRACTION}
#: Bodice fits: the chest's ease (m of girth), and how the side seam runs.
TOP_FITS = {"fitted": (0.05, 0.09), "loose": (0.14, 0.24)}
#: A sleeve's every row holds at least this much more than the arm's girth (m of girth).
ARM_EASE = 2.0 * np.pi * MIN_GAP + 0.02
#: Over this far from the armhole the sleeve's rows pass from the armhole's loop to the arm's.
CAP_BLEND = 0.04
#: The arm's angle below the level (degrees) that a sleeve's cap is drawn for: its crown rises
#: by that angle (in radians) times the arm's root's height, the length the top of a sleeve needs
#: over its underarm when the arm comes down by it, at most CAP_RISE_SHARE of the sleeve's length.
#: The rest pose holds the arms about 40 degrees down: a flat cap (0, the T-pose's) pulled the
#: shoulders' cloth there to 1.09-1.10 times its length.
CAP_ANGLES_DEG = (15.0, 25.0)
#: How far in from the arm's root a sleeveless top's strap ends (m), drawn: straps of 4.4-7.3 cm
#: on the default body. Inset 1-2.5 cm, they were 3 cm, one face wide, and a dress hanging on them
#: stretched a face at their top to 1.75-1.90 in the library and past 2x on other bodies.
STRAP_INSET = (0.0, 0.006)
#: A long sleeve's cuff (a band sewn to its end, as long round as the sleeve's end, the sleeve that
#: much shorter): the share of long sleeves drawn with one, and its height (m), drawn.
CUFF_SHARE = 0.5
CUFF_HEIGHTS = (0.04, 0.07)
CAP_RISE_SHARE = 0.2
#: The neck's: its ease over the neck's girth where the shoulder seams meet it.
NECK_EASE = 2.0 * np.pi * MIN_GAP
_MIRRORED = {"back_left", "front_right", "sleeve_right", "cuff_right"}


def sample_top(rng, variant="short", stratum=None):
    """Seeded style parameters of a top: ``variant`` the sleeve (none, short or long,
    :data:`SLEEVE_LENGTHS`), ``fit`` fitted or loose (a library's tops take them in turn by
    ``stratum``), the chest's ease, the hem's height (as the shell shirt's: 8 cm either side of
    the crotch landmark), the front neckline's drop, the cuff's ease."""
    variant = variant or "short"
    if variant not in ("none", *SLEEVE_LENGTHS):
        raise LgnprepError(f"shirt variant {variant!r}: expected none, short or long")
    fits = tuple(TOP_FITS)
    u = rng.uniform()
    fit = fits[int(stratum[0]) % len(fits)] if stratum is not None and stratum[1] > 1 else fits[int(u > 0.5)]
    return {"variant": variant, "fit": fit, "chest_ease": float(rng.uniform(*TOP_FITS[fit])),
            "hem_above_crotch": float(rng.uniform(-0.08, 0.08)), "neck_drop": float(rng.uniform(0.0, 0.06)),
            "sleeve_fraction": float(rng.uniform(*SLEEVE_LENGTHS[variant])) if variant != "none" else 0.0,
            "cuff_ease": float(rng.uniform(0.04, 0.12)), "armhole_inset": float(rng.uniform(*STRAP_INSET)),
            "cap_angle_deg": float(rng.uniform(*CAP_ANGLES_DEG)),
            # drawn last, so that a top's other draws are as they were (a long sleeve's only)
            "cuff_height": float(rng.uniform(*CUFF_HEIGHTS)) if rng.uniform() < CUFF_SHARE else 0.0}


def _clipped_hull(mesh, y, x_cut):
    """``(K, 2)`` ``(x, z)``: the convex hull of the body's section at height ``y`` clipped to
    ``|x| <= x_cut`` (the arms left out), counter-clockwise; None where nothing is left."""
    from scipy.spatial import ConvexHull

    section = mesh.section(plane_origin=[0.0, y, 0.0], plane_normal=[0.0, 1.0, 0.0])
    if section is None:
        return None
    kept = []
    for polyline in section.discrete:
        p = np.asarray(polyline)[:, [0, 2]]
        inside = np.abs(p[:, 0]) <= x_cut
        kept.append(p[inside])
        a, b = p[:-1], p[1:]
        for bound in (x_cut, -x_cut):
            cross = (a[:, 0] - bound) * (b[:, 0] - bound) < 0
            s = (bound - a[cross, 0]) / (b[cross, 0] - a[cross, 0])
            kept.append(a[cross] + s[:, None] * (b[cross] - a[cross]))
    points = np.concatenate(kept) if kept else np.zeros((0, 2))
    if len(points) < 3:
        return None
    return points[ConvexHull(points).vertices]


def _halves(ring, z_side, clipped):
    """A ring from :func:`_offset_curve` (from the centre front, clockwise towards +X) split into
    its front half and its back half: at the arm's root (``clipped``: the section was cut there,
    the ring's straight side at its largest x), the front half ends at the root's front and the back
    half starts at its back; elsewhere both at the side, where the ring crosses ``z_side`` (the
    arm root's middle) on the +X side. The back half runs round to the centre back."""
    right = ring[:, 0] >= ring[:, 0].max() - 1e-7
    first, last = int(np.argmax(right)), len(ring) - 1 - int(np.argmax(right[::-1]))
    if not clipped or np.ptp(ring[right, 1]) < 1e-3:  # split at the side
        crossing = [k for k in range(len(ring) - 1) if ring[k, 1] >= z_side > ring[k + 1, 1] and ring[k, 0] > 0]
        if not crossing:
            raise LgnprepError("shirt: the body's section has no side")
        k = crossing[0]
        s = (ring[k, 1] - z_side) / (ring[k, 1] - ring[k + 1, 1])
        point = ring[k] + s * (ring[k + 1] - ring[k])
        ring = np.vstack([ring[:k + 1], point, ring[k + 1:]])
        first = last = k + 1
    back = None
    for k in range(last, len(ring) - 1):
        if ring[k, 0] > 0.0 >= ring[k + 1, 0]:
            s = ring[k, 0] / (ring[k, 0] - ring[k + 1, 0])
            back = np.vstack([ring[last:k + 1], ring[k] + s * (ring[k + 1] - ring[k])])
            break
    if back is None or first == 0:
        raise LgnprepError("shirt: the body's section does not cross its middle")
    return ring[:first + 1], back


class TopMeasurements:
    """What a top's program reads off the making-pose body (metres, the body's frame; the left
    side, +X): the arm's root plane ``x_cut``, the armpit's and the root's top's heights, the
    neck's side point, rows (:meth:`row`) from the hem up, and the arm's bones."""

    def __init__(self, body):
        import trimesh

        from lgnprep.garments.synth import Landmarks

        marks = Landmarks.from_body(body)
        self.body = body
        self.mesh = trimesh.Trimesh(body.vertices, body.faces, process=False)
        self.crotch_y = float(marks.crotch_y)
        self.shoulder, self.elbow, self.wrist = (np.asarray(p[0], np.float64) for p in
                                                 (marks.shoulder, marks.elbow, marks.wrist))
        self.x_cut = ARM_CUT * float(self.shoulder[0])
        root = _nearest_loop(self.mesh, [self.x_cut, 0.0, 0.0], [1.0, 0.0, 0.0], self.shoulder)
        self.pit_y, self.root_top_y = float(root[:, 1].min()), float(root[:, 1].max())
        self.side_z = float(0.5 * (root[:, 2].min() + root[:, 2].max()))
        self.neck_y = float(marks.neck[1])
        neck = _nearest_loop(self.mesh, [0.0, self.neck_y, 0.0], [0.0, 1.0, 0.0], marks.neck)
        self.neck_girth = _perimeter(_hull2(neck[:, [0, 2]]))
        # the arms lie level at the armpit's height and above: below, nothing is clipped (the hips
        # may be wider than the arm's root)
        self._exact = {}
        axis = [self.shoulder + (self.x_cut - self.shoulder[0]) / (self.elbow[0] - self.shoulder[0])
                * (self.elbow - self.shoulder), self.elbow, self.wrist]
        self.arm_axis = np.array(axis)

    def hull(self, y):
        """The clipped section's hull at height ``y`` exactly (the arms clipped from just below the
        armpit up), once per height."""
        key = round(float(y), 9)
        if key not in self._exact:
            self._exact[key] = _clipped_hull(self.mesh, key, self.x_cut if key > self.pit_y - 0.005 else np.inf)
        hull = self._exact[key]
        if hull is None:
            raise LgnprepError(f"shirt: the body has no section at height {y:.3f} m")
        return hull

    def halves(self, y, offset=0.0):
        """The front and back halves (:func:`_halves`) of the clipped hull at ``y``, offset out."""
        hull = self.hull(y)
        clipped = y > self.pit_y - 0.005 and hull[:, 0].max() >= self.x_cut - 1e-9
        return _halves(_offset_curve(hull, max(offset, 1e-6)), self.side_z, clipped)

    def half_lengths(self, y):
        front, back = self.halves(y)
        return _polyline_length(front), _polyline_length(back)

    def girth(self, y):
        return _perimeter(self.hull(y))

    def arm_length(self):
        """``(root to elbow, elbow to wrist)`` along the bones."""
        a = self.arm_axis
        return float(np.linalg.norm(a[1] - a[0])), float(np.linalg.norm(a[2] - a[1]))

    def arm_frame(self, s):
        """``(point, along)``: the arm's axis at ``s`` from its root, and its direction there (the
        upper arm's turned to the forearm's over 4 cm either side of the elbow)."""
        a = self.arm_axis
        upper, lower = self.arm_length()
        d1, d2 = (a[1] - a[0]) / upper, (a[2] - a[1]) / lower
        point = a[0] + s * d1 if s <= upper else a[1] + (s - upper) * d2
        w = float(np.clip((s - upper + 0.04) / 0.08, 0.0, 1.0))
        w = w * w * (3 - 2 * w)
        along = (1 - w) * d1 + w * d2
        return point, along / np.linalg.norm(along)

    def arm_loop(self, s, offset):
        """``(C, 3)``: round the arm at ``s`` from its root, in the plane across it, the section's
        hull offset out by ``offset``, from the underarm by the front and the top; and the hull's
        perimeter (the arm's girth there)."""
        point, along = self.arm_frame(s)
        loop = _nearest_loop(self.mesh, point, along, point)
        down = np.array([0.0, -1.0, 0.0]) - along * -along[1]
        down /= np.linalg.norm(down)
        front = np.cross(along, down)
        if front[2] < 0:
            front = -front
        a, b = (loop - point) @ down, (loop - point) @ front
        hull = _hull2(np.stack([b, a], axis=1))  # (x, z) of _offset_curve: its start (x = 0, z > 0) the underarm
        ring = _offset_curve(hull, max(offset, 1e-6))
        return point + ring[:, 1:2] * down + ring[:, 0:1] * front, _perimeter(hull)

    def arm_girth(self, s):
        return self.arm_loop(s, 0.0)[1]


def _hull2(points):
    from scipy.spatial import ConvexHull

    return points[ConvexHull(points).vertices]


def _nearest_loop(mesh, origin, normal, near):
    """``(n, 3)``: the loop of the body's section by a plane nearest the point ``near``."""
    section = mesh.section(plane_origin=np.asarray(origin, np.float64), plane_normal=np.asarray(normal, np.float64))
    if section is None:
        raise LgnprepError("shirt: the body has no section where a measurement needs one")
    loops = [np.asarray(p) for p in section.discrete]
    if not loops:
        raise LgnprepError("shirt: the body has no section where a measurement needs one")
    return min(loops, key=lambda p: np.linalg.norm(p.mean(axis=0) - near))


def _fit_curve(start, end, depth, target):
    """A cubic Bézier from ``start`` to ``end`` (points ``(x, -v)``, ``start`` the lower), its two
    inner controls fitted (least squares, within the box of the rows' reach) so that its x at
    each ``depth`` is ``target``, rising all along."""
    from scipy.optimize import least_squares

    start, end = np.asarray(start, np.float64), np.asarray(end, np.float64)
    t = np.linspace(0.0, 1.0, 400)[:, None]
    low_x, high_x = min(target.min(), start[0], end[0]) - 0.02, max(target.max(), start[0], end[0]) + 0.02

    def controls(h):
        return np.array([start, [h[0], h[1]], [h[2], h[3]], end])

    def misfit(h):
        p = controls(h)
        points = (1 - t) ** 3 * p[0] + 3 * (1 - t) ** 2 * t * p[1] + 3 * (1 - t) * t ** 2 * p[2] + t ** 3 * p[3]
        if not np.all(np.diff(points[:, 1]) > 0):
            return np.full(len(depth), 1.0)
        return np.interp(-depth, points[:, 1], points[:, 0]) - target

    rise = end[1] - start[1]
    first = [float(np.interp(-start[1] - 0.2 * rise, depth, target)), start[1] + 0.15 * rise,
             float(np.interp(-start[1] - 0.8 * rise, depth, target)), start[1] + 0.85 * rise]
    bounds = ([low_x, start[1] + 0.01 * rise, low_x, start[1] + 0.01 * rise],
              [high_x, end[1] - 0.01 * rise, high_x, end[1] - 0.01 * rise])
    first = np.clip(first, np.array(bounds[0]) + 1e-9, np.array(bounds[1]) - 1e-9)
    best = least_squares(misfit, first, bounds=bounds)
    return controls(best.x).tolist(), float(np.abs(misfit(best.x)).max())


def _counted(name, points, count, kind="line"):
    """A line, or a cubic Bézier through its four control ``points``, in ``count`` even pieces
    (a sleeve's cap, sampled as its armhole is)."""
    p = np.asarray(points, np.float64)
    if kind == "line":
        return Edge(name, "line", p[0] + np.linspace(0.0, 1.0, count + 1)[:, None] * (p[1] - p[0]),
                    {"from": p[0].tolist(), "to": p[1].tolist()})
    return Edge(name, "bezier", _resampled(_bezier_points(p), count), {"controls": p.tolist()})


def _crown(width, rise):
    """A cap's half from its crown ``(width, rise)`` down to the underarm ``(0, 0)``: level at both."""
    return [[width, rise], [0.5 * width, rise], [0.5 * width, 0.0], [0.0, 0.0]]


def _crown_width(length, rise, count):
    """The width of the cap's half (:func:`_crown`) that ``count`` even pieces make ``length`` long."""
    lo, hi = 0.0, length
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _counted("cap", _crown(mid, rise), count, "bezier").length < length:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _edges(specs, spacing, mirrored):
    """Edges from ``(name, [(kind, points), ...])`` drawn counter-clockwise in the left side's
    layout; ``mirrored`` mirrors them in x (reversed, so still counter-clockwise), from the first."""
    if mirrored:
        flip = lambda spec: (spec[0], [[-x, y] for x, y in spec[1][::-1]], *spec[2:])  # noqa: E731
        specs = [(name, [flip(part) for part in parts[::-1]]) for name, parts in specs[::-1]]
        specs = specs[-1:] + specs[:-1]
    edges = []
    for name, parts in specs:
        curves = [_counted(f"{name}_{k}", part[1], part[2], part[0]) if len(part) > 2 else
                  line(f"{name}_{k}", *part[1], spacing) if part[0] == "line" else bezier(f"{name}_{k}", part[1], spacing)
                  for k, part in enumerate(parts)]
        edge = curves[0] if len(curves) == 1 else _joined(name, curves)
        edges.append(Edge(name, edge.kind, edge.points, edge.spec))
    return tuple(edges)


def top_pattern(measure, params, spacing):
    """A top's panels drawn from ``measure`` (:class:`TopMeasurements`) and ``params``
    (:func:`sample_top`): four half bodices and, when it has them, two sleeves (module docstring)."""
    variant, fit, ease = params["variant"], params["fit"], params["chest_ease"]
    sleeved = variant != "none"
    top = measure.neck_y  # v = 0: the neck's side point's height
    hem_y = params["hem_y"] if "hem_y" in params else measure.crotch_y + params["hem_above_crotch"]
    inset = 0.0 if sleeved else params["armhole_inset"]
    cuff_height = float(params.get("cuff_height", 0.0)) if variant == "long" else 0.0  # a long sleeve's only
    # the underarm 1.5 cm below the armpit (and a strap's armhole lower still): its rows clear of
    # those clipped at the arm's root
    pit_y = measure.pit_y - 0.015 - 0.5 * inset - float(params.get("armhole_drop", 0.0))  # a coat's lower
    length, v_pit, v_sp = top - hem_y, top - pit_y, top - measure.root_top_y
    if not sleeved:  # the strap ends on the shoulder's ridge, inset from the arm's root (higher up its slope)
        slope = (top - measure.root_top_y) / max(measure.x_cut - measure.neck_girth / (2.0 * np.pi), 0.02)
        v_sp -= inset * slope
    if v_sp <= 0.01 or v_pit <= v_sp + 0.05 or length <= v_pit + 0.05:
        raise LgnprepError("shirt: the body's armpit, shoulder and hem do not leave a bodice")

    def ease_at(v):  # the shoulder's is the neck's; the chest's from the armpit down
        return NECK_EASE + (ease - NECK_EASE) * float(np.clip((v - v_sp) / (v_pit - v_sp), 0.0, 1.0))

    def full(v, side):  # the row's whole length at depth v from the centre line: the body's and its ease
        front, back = measure.half_lengths(top - v)
        return (front if side == "front" else back) + ease_at(v) / 4.0

    # the side seam, the same for front and back: each a quarter of the girth and ease
    below = np.arange(v_pit, length + 1e-9, 0.01)
    quarter = np.array([(measure.girth(top - v) + ease) / 4.0 for v in below])
    waist_v = float(np.clip(top - (measure.crotch_y + 0.15), v_pit + 0.03, length - 0.03))
    if fit == "loose":
        side_points = [(float(quarter.max()), v_pit), (float(quarter.max()), length)]
    else:
        at = lambda v: float(np.interp(v, below, quarter))  # noqa: E731
        side_points = [(at(v_pit), v_pit), (max(at(waist_v), 0.0), waist_v), (at(length), length)]
    # hold every row's girth and the smallest ease whatever the line does
    need = np.array([(measure.girth(top - v) + 2.0 * np.pi * MIN_GAP + 0.01) / 4.0 for v in below])
    line_x = np.interp(below, [v for _, v in side_points], [x for x, _ in side_points])
    lift = float(max(0.0, (need - line_x).max()))
    side_points = [(x + lift, v) for x, v in side_points]
    if "hem_x" in params:  # a dress's bodice: its hem as long as its skirt's waist, to the micrometre
        side_points[-1] = (float(params["hem_x"]), side_points[-1][1])
    side_top = side_points[0][0]
    half = {}
    for side in ("front", "back"):
        rows = np.arange(v_sp, v_pit + 1e-9, 0.01)
        target = np.array([full(v, side) - inset * min(1.0, (v - v_sp) / 0.04) for v in rows])
        if not sleeved:
            # a strap's armhole falls from the shoulder point and widens to the underarm (a parabola
            # at most): following the body's section, just under the shoulder's ridge it ran out 3.5 cm
            # in 4 mm, a lip that stood up in a point, its faces stretched past 2x by the dress's weight
            s = (rows - v_sp) / (v_pit - v_sp)
            target = np.minimum(target, target[0] + (side_top - target[0]) * s ** 2)
        shoulder = (float(target[0]), v_sp)
        controls, misfit = _fit_curve([side_top, -v_pit], [shoulder[0], -v_sp], rows, target)
        half[side] = {"armhole": controls, "shoulder_x": shoulder[0], "misfit": misfit}
    # the shoulder seam: a line up to the neck's side point, as long at the back as at the front
    neck_x = {"front": (measure.neck_girth + NECK_EASE) / 4.0}
    neck_x["back"] = half["back"]["shoulder_x"] - (half["front"]["shoulder_x"] - neck_x["front"])
    necks = {"front": 0.02 + params["neck_drop"], "back": 0.015}
    # a strap (no sleeve) is sewn in two pieces at least, so that it is two faces wide, not one
    strap = 0 if sleeved else max(2, int(round(float(np.hypot(half["front"]["shoulder_x"] - neck_x["front"], v_sp))
                                                   / spacing)))
    panels = []
    for name, side, leg in (("front_left", "front", "left"), ("back_left", "back", "left"),
                            ("front_right", "front", "right"), ("back_right", "back", "right")):
        h, nx, nv = half[side], neck_x[side], necks[side]
        sx = h["shoulder_x"]
        # a coat's fronts stop short of the centre line (``front_slit``): open, their edges apart
        c = float(params.get("front_slit", 0.0)) if side == "front" else 0.0
        hem = ("line", ([c, -length], [side_points[-1][0], -length]))
        specs = [("hem", [(*hem, int(params["hem_count"])) if "hem_count" in params else hem]),
                 ("side", [("line", ([x0, -v0], [x1, -v1])) for (x0, v0), (x1, v1) in
                           zip(side_points[::-1][:-1], side_points[::-1][1:])]),
                 ("armhole", [("bezier", h["armhole"])]),
                 ("shoulder", [("line", ([sx, -v_sp], [nx, 0.0]), strap) if strap else ("line", ([sx, -v_sp], [nx, 0.0]))]),
                 ("neckline", [("bezier", ([nx, 0.0], [nx, -0.55 * nv], [max(0.45 * nx, c), -nv], [c, -nv]))]),
                 ("centre", [("line", ([c, -nv], [c, -length]))])]
        edges = _edges(specs, spacing, name in _MIRRORED)
        sides_v, sides_x = [v for _, v in side_points], [x for x, _ in side_points]

        def whole(v):  # the row's whole length: the shoulder seam's, the body's and ease, the side seam's
            if v <= v_sp:
                return nx + (sx - nx) * v / v_sp
            if v < v_pit:
                return full(v, side)
            return float(np.interp(v, sides_v, sides_x))

        depths = sorted(set(np.round(np.arange(0.0, length + 0.0101, 0.01), 4)) | {float(v_sp), float(v_pit)}
                        | {float(v) for v in sides_v})
        rows = {"kind": "bodice", "leg": leg, "mirror": name in _MIRRORED,
                "full": [[float(v), round(whole(v), 6)] for v in depths]}
        panels.append(Panel(name, edges, rows, side))
    stitches = [(("front_left", "centre"), ("front_right", "centre"))] if "front_slit" not in params else []
    stitches += [(("back_left", "centre"), ("back_right", "centre")),
                 (("front_left", "side"), ("back_left", "side")), (("front_right", "side"), ("back_right", "side")),
                 (("front_left", "shoulder"), ("back_left", "shoulder")),
                 (("front_right", "shoulder"), ("back_right", "shoulder"))]
    design = {**params, "neck_y": top, "hem_y": hem_y, "length": length, "pit_y": pit_y, "shoulder_y": top - v_sp,
              "x_cut": measure.x_cut, "side": [[x, -v] for x, v in side_points],
              "armhole_misfit_m": max(half[s]["misfit"] for s in half),
              "cuff_height": cuff_height}
    if sleeved:
        bodice = {panel.name: panel for panel in panels}
        front_hole, back_hole = bodice["front_left"].edge("armhole"), bodice["back_left"].edge("armhole")
        a_f, a_b = front_hole.length, back_hole.length
        upper, lower = measure.arm_length()
        reach = upper * params["sleeve_fraction"] if variant == "short" else upper + lower * params["sleeve_fraction"]
        sleeve = reach - cuff_height  # the sleeve's panel; a cuff goes on to the reach
        cap = a_f + a_b
        count_f, count_b = len(front_hole.points) - 1, len(back_hole.points) - 1
        # the cap's crown, at the top of the arm, rises for an arm that comes down by cap_angle_deg
        # (CAP_ANGLES_DEG); its two halves as long as their armholes, so the sleeve's width (the
        # halves' widths) is a little less than the cap
        rise = min(np.radians(params.get("cap_angle_deg", 0.0)) * (measure.root_top_y - measure.pit_y),
                   CAP_RISE_SHARE * sleeve)
        w_f, w_b = (_crown_width(a_f, rise, count_f), _crown_width(a_b, rise, count_b)) if rise > 0 else (a_f, a_b)
        width = w_f + w_b
        cuff = measure.arm_girth(sleeve) + params["cuff_ease"]
        # nearer the root the rows pass from the armhole's loop (a sleeve shorter than that: its cuff's row)
        steps = np.append(np.arange(1.5 * CAP_BLEND, sleeve, 0.01), sleeve)
        need = np.array([measure.arm_girth(s) + ARM_EASE for s in steps])
        # the sleeve narrows linearly from the cap to the cuff, no row below the arm's need
        taper = min((width - cuff) / 2.0, float(np.min((width - need) / (2.0 * steps / sleeve))))
        design.update({"sleeve_length": reach, "sleeve_panel_length": sleeve, "cap": cap, "cap_rise": float(rise),
                       "sleeve_width": float(width),
                       "cuff": width - 2.0 * taper, "armhole_front": a_f, "armhole_back": a_b})
        back_half = [[width - x, y] for x, y in _crown(w_b, rise)][::-1]  # from the back's underarm up to the crown
        specs = [("cuff", [("line", ([taper, -sleeve], [width - taper, -sleeve]))]),
                 ("underarm_back", [("line", ([width - taper, -sleeve], [width, 0.0]))]),
                 ("cap_back", [("bezier", back_half, count_b) if rise > 0 else ("line", ([width, 0.0], [w_f, 0.0]), count_b)]),
                 ("cap_front", [("bezier", _crown(w_f, rise), count_f) if rise > 0 else
                                ("line", ([w_f, 0.0], [0.0, 0.0]), count_f)]),
                 ("underarm_front", [("line", ([0.0, 0.0], [taper, -sleeve]))])]
        for name, leg in (("sleeve_left", "left"), ("sleeve_right", "right")):
            panels.append(Panel(name, _edges(specs, spacing, name in _MIRRORED),
                                {"kind": "sleeve", "leg": leg, "mirror": name in _MIRRORED}, "sleeve"))
            stitches += [((f"front_{leg}", "armhole"), (name, "cap_front")), ((f"back_{leg}", "armhole"), (name, "cap_back")),
                         ((name, "underarm_front"), (name, "underarm_back"))]
        if cuff_height > 0.0:  # a band as long round as the sleeve's end, sampled as it is, point for point
            around, count = width - 2.0 * taper, len(panels[-1].edge("cuff").points) - 1
            band = [("hem", [("line", ([0.0, -cuff_height], [around, -cuff_height]))]),
                    ("underarm_back", [("line", ([around, -cuff_height], [around, 0.0]))]),
                    ("sleeve", [("line", ([around, 0.0], [0.0, 0.0]), count)]),
                    ("underarm_front", [("line", ([0.0, 0.0], [0.0, -cuff_height]))])]
            for name, cuff, leg in (("sleeve_left", "cuff_left", "left"), ("sleeve_right", "cuff_right", "right")):
                panels.append(Panel(cuff, _edges(band, spacing, cuff in _MIRRORED),
                                    {"kind": "cuff", "leg": leg, "mirror": cuff in _MIRRORED}, "cuff"))
                stitches += [((name, "cuff"), (cuff, "sleeve")), ((cuff, "underarm_front"), (cuff, "underarm_back"))]
    return Pattern("shirt", tuple(panels), tuple(stitches), design)


def _edge_fraction_points(panel, name, sign):
    """The flat points of one edge (front layout) and their arc-length fractions along it."""
    points = panel.edge(name).points * [sign, 1.0]
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    return points, along / along[-1]


def place_top(pattern, measure, points_of, step=0.005):
    """The 3-D start of every top panel's flat points (``points_of``: panel name to ``(n, 2)``)
    (module docstring); the right side is the left's mirror image."""
    design = pattern.design
    top = design["neck_y"]
    panels = {panel.name: panel for panel in pattern.panels}
    placed = {}
    # rows at the neck's side point, the shoulder point and the armpit, and evenly between
    v_sp, v_pit, length = top - design["shoulder_y"], top - design["pit_y"], design["length"]
    nodes = np.unique(np.concatenate([np.linspace(a, b, max(2, int(np.ceil((b - a) / step)) + 1))
                                      for a, b in ((0.0, v_sp), (v_sp, v_pit), (v_pit, length + step))]))
    for leg in ("left", "right"):
        rows = {}
        front, back = panels[f"front_{leg}"], panels[f"back_{leg}"]
        full_f = np.array(front.rows["full"])
        full_b = np.array(back.rows["full"])

        def row(key):
            if key not in rows:
                y = top - nodes[key]
                wf = float(np.interp(nodes[key], full_f[:, 0], full_f[:, 1]))
                wb = float(np.interp(nodes[key], full_b[:, 0], full_b[:, 1]))
                lf, lb = measure.half_lengths(y)
                offset = max(MIN_GAP, (wf + wb - lf - lb) / np.pi)
                f, b = measure.halves(y, offset)
                rows[key] = (np.c_[f[:, 0], np.full(len(f), y), f[:, 1]], np.c_[b[:, 0], np.full(len(b), y), b[:, 1]],
                             wf, wb)
            return rows[key]

        for panel in (front, back):
            sign = -1.0 if panel.rows["mirror"] else 1.0
            flat = points_of[panel.name] * [sign, 1.0]
            out = np.zeros((len(flat), 3))
            whole = np.array(panel.rows["full"])
            for n, (x, y) in enumerate(flat):
                v = float(np.clip(-y, 0.0, nodes[-1]))
                k = int(np.clip(np.searchsorted(nodes, v + 1e-9) - 1, 0, len(nodes) - 2))
                w = (v - nodes[k]) / (nodes[k + 1] - nodes[k])
                share = x / float(np.interp(v, whole[:, 0], whole[:, 1]))  # of the row's whole length, at its depth
                for key, weight in ((k, 1.0 - w), (k + 1, w)):
                    if weight > 1e-9:
                        curve_f, curve_b, _, _ = row(key)
                        if panel.side == "front":
                            out[n] += weight * _at_fraction(curve_f, share)
                        else:
                            out[n] += weight * _at_fraction(curve_b, 1.0 - share)
            placed[panel.name] = out
        sleeve, cuff = panels.get(f"sleeve_{leg}"), panels.get(f"cuff_{leg}")
        if sleeve is not None:
            placed[sleeve.name], on_cuff = _place_sleeve(pattern, measure, panels, placed, sleeve, leg, points_of, cuff)
            if cuff is not None:
                placed[cuff.name] = on_cuff
        if leg == "right":
            for name in (front.name, back.name) + tuple(p.name for p in (sleeve, cuff) if p is not None):
                placed[name] = placed[name] * [-1.0, 1.0, 1.0]
    return placed


def _place_sleeve(pattern, measure, panels, placed, sleeve, leg, points_of, cuff=None):
    """A sleeve's flat points round the arm: its cap row on the armholes' placed points (by
    their share of the armholes' flat length), its rows further on round the arm's loops; and
    its ``cuff``'s (None: none), on the loops past the sleeve's end, by their share round it.
    Returns ``(sleeve's points, cuff's or None)``."""
    from scipy.spatial import cKDTree

    design = pattern.design
    sign = -1.0 if sleeve.rows["mirror"] else 1.0
    # the armhole loop: the front's from the armpit up, then the back's down, as placed (left side)
    loop, lengths = [], []
    for side, name in (("front", f"front_{leg}"), ("back", f"back_{leg}")):
        panel = panels[name]
        s = -1.0 if panel.rows["mirror"] else 1.0
        flat = points_of[name] * [s, 1.0]
        edge = panel.edge("armhole").points * [s, 1.0]
        edge = edge if edge[0, 1] < edge[-1, 1] else edge[::-1]  # from the armpit up
        _, index = cKDTree(flat).query(edge)
        points = placed[name][index]
        if side == "back":
            points, edge = points[::-1], edge[::-1]
        loop.append(points if not loop else points[1:])
        # the cap's two edges are lines sampled evenly: its points lie at even steps of each armhole
        count = len(edge) - 1
        length = design["armhole_front" if side == "front" else "armhole_back"]
        lengths.append(np.full(count, length / count))
    cap_curve = np.concatenate(loop)
    cap_along = np.concatenate([[0.0], np.cumsum(np.concatenate(lengths))])
    sleeve_length, reach = design.get("sleeve_panel_length", design["sleeve_length"]), design["sleeve_length"]
    _, root_along = measure.arm_frame(0.0)
    flat = points_of[sleeve.name] * [sign, 1.0]
    left_edge, right_edge = sleeve.edge("underarm_front").points * [sign, 1.0], sleeve.edge("underarm_back").points * [sign, 1.0]
    left_by_y, right_by_y = _by_y(left_edge), _by_y(right_edge)
    # the flat cap from the front's underarm over the crown to the back's: its x, its height and
    # how far along it each point lies (the armhole loop's length at the same point)
    front_cap, back_cap = (sleeve.edge(name).points * [sign, 1.0] for name in ("cap_front", "cap_back"))
    front_cap = front_cap if front_cap[0, 0] < front_cap[-1, 0] else front_cap[::-1]
    back_cap = back_cap if back_cap[0, 0] < back_cap[-1, 0] else back_cap[::-1]
    flat_cap = np.concatenate([front_cap, back_cap[1:]])
    width = float(flat_cap[-1, 0] - flat_cap[0, 0])
    loops = {}

    def arm_row(key):
        if key not in loops:
            s = min(key * 0.005, reach)
            width = np.interp(-s, *right_by_y) - np.interp(-s, *left_by_y)
            ring, girth = measure.arm_loop(s, 0.0)
            offset = max(MIN_GAP, (width - girth) / (2.0 * np.pi))
            ring, _ = measure.arm_loop(s, offset)
            loops[key] = np.vstack([ring, ring[:1]])
        return loops[key]

    def on_arm(s, fraction):  # on the arm's loops s along it, fraction round
        k = int(np.floor(s / 0.005 + 1e-9))
        t = s / 0.005 - k
        return sum(weight * _at_fraction(arm_row(key), fraction) for key, weight in ((k, 1.0 - t), (k + 1, t))
                   if weight > 1e-9)

    out = np.zeros((len(flat), 3))
    for n, (x, y) in enumerate(flat):
        x_left = np.interp(y, *left_by_y)
        x_right = np.interp(y, *right_by_y)
        fraction = float(np.clip((x - x_left) / (x_right - x_left), 0.0, 1.0))
        # below the cap's height there, the crown's rise taken up evenly down to the cuff: the cap
        # row on the armhole, the cuff's across the arm (in the level arm, the top of the sleeve
        # starts gathered by as much as it needs for an arm that comes down)
        rise = float(np.interp(fraction * width, flat_cap[:, 0], flat_cap[:, 1]))
        s = max(0.0, rise - y) * sleeve_length / (sleeve_length + rise)
        # point for point: the cap's k-th point is the armhole's k-th
        along_cap = float(np.interp(fraction * width, flat_cap[:, 0], cap_along))
        on_cap = np.stack([np.interp(along_cap, cap_along, cap_curve[:, k]) for k in range(3)]) + s * root_along
        w = float(np.clip(s / CAP_BLEND, 0.0, 1.0))
        w = w * w * (3 - 2 * w)
        if w <= 0.0:
            out[n] = on_cap
            continue
        out[n] = (1.0 - w) * on_cap + w * on_arm(s, fraction)
    if cuff is None:
        return out, None
    # the cuff's rows go on from the sleeve's end, its flat length round mapped by its share
    band = points_of[cuff.name] * [-1.0 if cuff.rows["mirror"] else 1.0, 1.0]
    around = float(cuff.edge("hem").length)
    return out, np.array([on_arm(sleeve_length - y, float(np.clip(x / around, 0.0, 1.0))) for x, y in band])


def _by_y(edge):
    """``(ys, xs)`` of an edge's points in increasing y (for np.interp)."""
    order = np.argsort(edge[:, 1])
    return edge[order, 1], edge[order, 0]


def sample_dress(rng, variant="none", stratum=None):
    """Seeded style parameters of a dress: its bodice's (:func:`sample_top`: the sleeve, the fit)
    and its skirt's (:func:`lgnprep.garments.design.sample_skirt`: the shape, taken in turn by a
    library's dresses through ``stratum``, the hem, the ease, and where the waist seam sits: 3 cm
    below to 2 cm above the natural waist)."""
    from lgnprep.garments.design import sample_skirt

    bodice = sample_top(rng, variant or "none")
    skirt = sample_skirt(rng, stratum=stratum)
    return {**bodice, "skirt": skirt}


def dress_pattern(measure, params, spacing):
    """A dress's panels: a top's bodice (:func:`top_pattern`) ending at the waist seam, and a
    skirt's two panels (:func:`lgnprep.garments.design.skirt_pattern`) whose waist, in two halves
    each, is as long as the bodice halves' hems (equal to the micrometre, sampled alike), sewn
    to them (``measure``: :class:`lgnprep.garments.design.Measurements`)."""
    from lgnprep.garments.design import Panel, Pattern, skirt_pattern

    skirt_params = {**params["skirt"], "band_height": 0.0}  # the bodice is its waistband
    waist_y = measure.waist_y + skirt_params["waist_above"]
    bodice_params = {k: v for k, v in params.items() if k != "skirt"}
    bodice = top_pattern(measure.top, {**bodice_params, "hem_y": waist_y}, spacing)
    quarter = bodice.design["side"][-1][0]
    skirt = skirt_pattern(measure, {**skirt_params, "panel_waist": 2.0 * quarter, "split_waist": True}, spacing)
    half = skirt.panel("front").edge("waist_right")
    bodice = top_pattern(measure.top, {**bodice_params, "hem_y": waist_y, "hem_x": half.length,
                                       "hem_count": len(half.points) - 1}, spacing)
    panels = bodice.panels + tuple(Panel(f"skirt_{p.name}", p.edges, p.rows, p.side) for p in skirt.panels)
    stitches = bodice.stitches + (
        (("skirt_front", "right"), ("skirt_back", "left")), (("skirt_front", "left"), ("skirt_back", "right")),
        (("front_left", "hem"), ("skirt_front", "waist_right")), (("front_right", "hem"), ("skirt_front", "waist_left")),
        (("back_left", "hem"), ("skirt_back", "waist_left")), (("back_right", "hem"), ("skirt_back", "waist_right")))
    design = {**bodice.design, "skirt": skirt.design, "hem_y": skirt.design["hem_y"], "waist_y": waist_y}
    return Pattern("dress", panels, stitches, design)


def place_dress(pattern, measure, points_of, spacing):
    """A dress's flat points round the body: its bodice as a top's (:func:`place_top`), its skirt
    as a skirt's (``design.place_rows``); the waist seam, placed by the two within a few
    centimetres, meets half way (``design.sew``)."""
    from lgnprep.garments.design import Panel, Pattern, _place_skirt

    bodice = Pattern("shirt", tuple(p for p in pattern.panels if not p.name.startswith("skirt_")), (),
                     {**pattern.design, "hem_y": pattern.design["waist_y"]})
    skirt = Pattern("skirt", tuple(Panel(p.name[len("skirt_"):], p.edges, p.rows, p.side) for p in pattern.panels
                                   if p.name.startswith("skirt_")), (), pattern.design["skirt"])
    placed = place_top(bodice, measure.top, points_of)
    below = _place_skirt(skirt, measure, {p.name: points_of[f"skirt_{p.name}"] for p in skirt.panels}, spacing)
    placed.update({f"skirt_{name}": points for name, points in below.items()})
    return placed


#: A coat's fronts stop this far short of the centre line (m: its opening, as the shell coat's
#: slit), its chest's ease (m of girth: it goes over a top), its hem from 5 cm above to 30 cm
#: below the knee (as the shell coat's).
COAT_SLIT = (0.02, 0.035)
COAT_EASE = {"fitted": (0.12, 0.18), "loose": (0.20, 0.32)}
#: A coat's sleeve goes over a shirt's: its armhole lower (m, drawn), so that its cap (as long as
#: the armhole) and its sleeve are wider, and its cuff's ease larger than any shirt's (12 cm) and
#: the two cloth contacts (2 pi x 8 mm). With a shirt's (a cuff 25.5 cm round over a shirt's 30.5,
#: its cap 2.8 cm wider) a long coat crushed the long shirt's sleeve under it: the making drape
#: of the demo's o0002 ran to 3.4 m/s, its faces 3.9 times their length.
COAT_ARMHOLE_DROP = (0.03, 0.05)
COAT_CUFF_EASE = (0.20, 0.25)


def sample_coat(rng, variant="long", stratum=None):
    """Seeded style parameters of a coat: a top's (:func:`sample_top`: the sleeve, the fit in
    turn by ``stratum``), with a coat's ease, its hem by the knee and its open front."""
    params = sample_top(rng, variant or "long", stratum)
    params.update({"chest_ease": float(rng.uniform(*COAT_EASE[params["fit"]])),
                   "hem_above_knee": float(rng.uniform(-0.05, 0.3)), "front_slit": float(rng.uniform(*COAT_SLIT))})
    # drawn last, so that a coat's other draws are as they were
    params.update({"armhole_drop": float(rng.uniform(*COAT_ARMHOLE_DROP)), "cuff_ease": float(rng.uniform(*COAT_CUFF_EASE))})
    return params


def coat_pattern(measure, params, spacing):
    """A coat's panels: a top's (:func:`top_pattern`) whose fronts are open (not sewn at the
    centre, their edges ``front_slit`` short of it), its hem by the knee (``measure``:
    :class:`lgnprep.garments.design.Measurements`)."""
    from lgnprep.garments.design import Pattern

    hem_y = measure.knee_y + params["hem_above_knee"]
    top = top_pattern(measure.top, {**params, "hem_y": hem_y}, spacing)
    return Pattern("coat", top.panels, top.stitches, top.design)
