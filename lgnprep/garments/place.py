"""Placing an imported garment on the body by itself (``garments import --place auto``).

A garment made on another body sits wherever its file puts it: another origin (the pelvis, the
floor), another up axis, turned any way about it, made for a larger or smaller person. It is
moved by a similarity transform (scale, rotation, translation) in three steps:

1. **From any frame.** The garment's up axis is read off its openings (:func:`up_axis`), not
   the file's axes: a pair of loops alike in length are its sleeves, armholes or legs, and the
   line between them is level; of a top's other two loops the shorter is the neck, the longer
   the hem, and up runs from hem to neck; a pant's waist is its longest loop, above its legs; a
   skirt's waist is shorter than its hem. Where the openings leave the sign open (a strapless
   top's top and hem alike in length, an open coat), it is the one nearer the file's +Y, and
   both are tried. The garment is turned upright by the shortest turn, then about +Y so that
   its lateral openings lie along X. Its front is the side a top's neckline drops to, or an open
   coat's front opening faces (:data:`FRONT_CUE_M`); where there is no such cue (bottoms,
   strapless tops) both turns, or for a garment without lateral openings four turns a quarter
   apart, are tried by a quick fit of step 3, and the best start is fitted in full.
2. **Openings to landmarks.** The garment's boundary loops are named by where they are (tops:
   the neck is the highest loop, the sleeves or armholes the two most lateral ones; pants: the
   waist the highest, the legs the two lowest; skirts: waist and hem); the neck (tops) or waist
   (bottoms) gives the start's translation, onto the body's neck or waist.
3. **Cloth to body.** The transform (log-scale, a rotation vector on top of the start's
   rotation, the translation) is refined so that the cloth lies at one distance from the body:
   robust least squares (soft-L1, 1 cm scale) of ``d_body(x) - delta`` over the garment's
   vertices, ``delta`` a free parameter (the garment's looseness), plus the depth of any
   vertex inside the body (on a 3 mm scale, :data:`INSIDE_M`), plus the openings' distances
   to their landmarks (neck or waist point, the sleeve ends on the arm's bone line, the legs on
   the leg's), weighted as much as 1% of the vertices each.

**What it gets right, measured** (``tests/garments/test_place.py``; docs/garments.md): a
garment of the library moved to the pelvis's origin, turned by any angle about the vertical,
tilted by up to 10 degrees and scaled by 0.85-1.15 is placed the same from every frame, and
back within 1 cm (median vertex distance) of where it was made for the fitted garments
(shirts, pants, the sleeveless and long-sleeved dresses, the skirt). The loose ones (coats,
the short-sleeved dress with its flared skirt) come back 1.4-3 cm off with their scale 7-9%
small: the distance to the body does not pin the scale of a garment whose looseness varies
this much.

The fit is reported (scale, the rotation as a matrix, its angle about +Y and its tilt from +Y,
translation, ``delta``, the median distance residual, the share of the cloth inside the body,
each opening's residual, the up axis found in the file); a poor fit is refused with those
numbers. The intersection correction of ``lgnprep combine`` removes what still crosses.
"""

import numpy as np
import scipy.optimize
import scipy.spatial.transform

from lgnprep.errors import LgnprepError
from lgnprep.garments.repair import boundary_loops
from lgnprep.garments.synth import Landmarks
from lgnprep.geometry.sdf import DistanceTree

#: Refused above these: median |d_body - delta| (m), share of vertices inside the body, scale change.
MAX_RESIDUAL_M = 0.03
MAX_INSIDE = 0.35
SCALE_RANGE = (0.7, 1.4)
#: Refused when an opening ends farther than this (m) from its landmark (the neck point, the arm
#: or leg line): the garment is not where it is worn (DiffAvatar's polo placed upside down had
#: its openings 24-29 cm off; placed right, its collar is 6.9 cm off).
MAX_OPENING_M = 0.10
#: Vertices used by the fit (a seeded subset of larger garments).
FIT_VERTICES = 3000


def _rotation(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


#: Each part's line runs this far beyond the end of the body (m), so that it leaves every garment.
BEYOND_M = 0.5
#: The arm lines' elevations from the horizontal (degrees): A-pose to above the T-pose.
ARM_ELEVATIONS_DEG = (-60.0, 30.0)
#: Categories worn from the shoulders (their top is placed at the shoulders' height).
TOPS = ("shirt", "coat", "dress")


def _swung(chain, pivot, elevations, tilts, side):
    """Copies of a limb's polyline turned rigidly about ``pivot``: by each elevation in the
    body's frontal plane (radians, + raises the limb sideways; ``side`` +1 for the left) and each
    tilt forward (radians, about X)."""
    lines = []
    for elevation in elevations:
        c, s = np.cos(side * elevation), np.sin(side * elevation)
        frontal = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        for tilt in tilts:
            c, s = np.cos(tilt), np.sin(tilt)
            forward = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
            lines.append((chain - pivot) @ (forward @ frontal).T + pivot)
    return lines


def skeleton(body):
    """``{part: [polyline (K, 3), ...]}``: lines from inside the torso out through each part of
    the body and on beyond its end (``BEYOND_M``): the neck and head, each arm through its joints
    and fingertips, each leg through its joints and below the foot, and the torso from the hips
    up to the chest. A garment's openings are the loops these lines pass through. A garment made
    on a body posed otherwise holds its sleeves and legs elsewhere, so each limb comes in copies
    swung about its shoulder or hip: arms from 60 degrees below the horizontal to 30 above it
    (``ARM_ELEVATIONS_DEG``; lower, a hanging arm's line runs along the hip's cloth) and 25
    degrees forward or back, legs from 5 degrees in to 20 out and 15 forward or back."""
    marks = Landmarks.from_body(body)
    v = body.vertices
    pelvis = marks.hip.mean(axis=0)
    chest = marks.shoulder.mean(axis=0) - [0.0, 0.08, 0.0]  # below any neckline, inside every top
    head = v[np.argmax(v[:, 1])]
    lines = {"neck": [np.array([chest, marks.neck, head, head + [0.0, BEYOND_M, 0.0]])],
             "torso": [np.array([pelvis, chest])]}
    arm_tilts = np.radians([-25.0, 0.0, 25.0])
    leg_swings = np.radians(np.arange(-5.0, 20.1, 5.0)), np.radians([-15.0, 0.0, 15.0])
    for k, side in enumerate(("left", "right")):
        sign = 1.0 if k == 0 else -1.0
        tip = v[np.argmax(v[:, 0])] if k == 0 else v[np.argmin(v[:, 0])]
        out = (tip - marks.wrist[k]) / np.linalg.norm(tip - marks.wrist[k])
        arm = np.array([marks.shoulder[k], marks.elbow[k], marks.wrist[k], tip, tip + BEYOND_M * out])
        reach = marks.wrist[k] - marks.shoulder[k]
        elevation = np.arctan2(reach[1], abs(reach[0]))  # the arm's own, from the horizontal
        swings = np.radians(np.arange(ARM_ELEVATIONS_DEG[0], ARM_ELEVATIONS_DEG[1] + 0.1, 7.5)) - elevation
        lines[f"{side} arm"] = [np.concatenate([[chest], line])
                                for line in _swung(arm, marks.shoulder[k], swings, arm_tilts, sign)]
        leg = np.array([marks.hip[k], marks.knee[k], marks.ankle[k], marks.ankle[k] - [0.0, BEYOND_M, 0.0]])
        lines[f"{side} leg"] = [np.concatenate([[pelvis], line])
                                for line in _swung(leg, marks.hip[k], *leg_swings, sign)]
    return lines


def rough_offset(vertices, category, body):
    """A translation putting the garment about where it is worn (its top at the shoulders, or
    at the waist for a bottom, centred on the body there): enough to tell which loops the body
    passes through before the placement proper, which needs the openings."""
    marks = Landmarks.from_body(body)
    top_y = float(marks.shoulder[:, 1].mean()) if category in TOPS else marks.waist_y
    band = vertices[vertices[:, 1] > vertices[:, 1].max() - 0.25]
    torso = body.vertices[(np.abs(body.vertices[:, 1] - top_y + 0.125) < 0.125)
                          & (np.abs(body.vertices[:, 0]) < np.abs(marks.shoulder[:, 0]).min())]
    middle = lambda points, k: 0.5 * (points[:, k].min() + points[:, k].max())  # noqa: E731
    return np.array([middle(torso, 0) - middle(band, 0), top_y - vertices[:, 1].max(),
                     middle(torso, 2) - middle(band, 2)])


#: The top of an open coat's front loop (its collar at the back of the neck): its points this
#: near (m) to the loop's highest.
COLLAR_BAND_M = 0.03


def _collar(points):
    """The top of an open coat's front loop (hem, both front edges and neckline): the centroid
    of its points within :data:`COLLAR_BAND_M` of its highest."""
    return points[points[:, 1] > points[:, 1].max() - COLLAR_BAND_M].mean(axis=0)


def openings(vertices, faces, category, sleeve=None):
    """``{name: centroid (3,)}`` of the garment's openings, named by their positions. A sleeveless
    top with fewer than 4 openings (strapless, halter) names only its highest, ``top``. An open
    coat's front loop (its longest, from the hem up both front edges round the neck) gives the
    ``collar``: the top of that loop."""
    boundary = boundary_loops(vertices, faces)
    loops = [vertices[half[:, 0]].mean(axis=0) for half, _ in boundary]
    if len(loops) < 2:
        return {}
    centres = np.array(loops)
    order = np.argsort(centres[:, 1])
    if category == "coat" and len(loops) == 3:
        collar = _collar(vertices[boundary[0][0][:, 0]])
        pair = centres[1:]
        return {"collar": collar, "left sleeve": pair[np.argmax(pair[:, 0])],
                "right sleeve": pair[np.argmin(pair[:, 0])]}
    if category in ("pant",) and len(loops) >= 3:
        legs = centres[order[:2]]
        left, right = legs[np.argmax(legs[:, 0])], legs[np.argmin(legs[:, 0])]
        return {"waist": centres[order[-1]], "left leg": left, "right leg": right}
    if category == "skirt":
        return {"waist": centres[order[-1]], "hem": centres[order[0]]}
    if category in TOPS and sleeve == "none" and len(loops) < 4:
        return {"top": centres[order[-1]], **({"hem": centres[order[0]]} if category == "dress" else {})}
    named = {"neck": centres[order[-1]]}
    middle = np.median(vertices[:, 0])
    if len(loops) >= 3:
        lateral = np.argsort(-np.abs(centres[:, 0] - middle))[:2]
        pair = centres[lateral]
        named["left sleeve"], named["right sleeve"] = pair[np.argmax(pair[:, 0])], pair[np.argmin(pair[:, 0])]
    return named


def _targets(body, category, sleeve):
    """Body landmarks of each opening: ``{name: (point (3,), direction (3,) or None)}`` (a point,
    or a line through it along the direction)."""
    marks = Landmarks.from_body(body)
    waist = np.array([0.0, marks.waist_y, float(np.median(body.vertices[np.abs(body.vertices[:, 1] - marks.waist_y)
                                                                        < 0.02][:, 2]))])
    # a strapless or halter top's top opening: on the vertical through the neck, at its own height
    targets = {"neck": (marks.neck, None), "waist": (waist, None), "top": (marks.neck, np.array([0.0, 1.0, 0.0])),
               # an open coat's collar lies behind the neck: on the line through it front to back
               "collar": (marks.neck, np.array([0.0, 0.0, 1.0]))}
    for side, k in (("left", 0), ("right", 1)):
        joint = marks.elbow[k] if sleeve in (None, "none", "short") else marks.wrist[k]
        start = marks.shoulder[k]
        targets[f"{side} sleeve"] = (joint, joint - start)
        targets[f"{side} leg"] = (marks.knee[k], marks.ankle[k] - marks.hip[k])
    targets["hem"] = (np.array([0.0, marks.knee[:, 1].mean(), waist[2]]), np.array([0.0, 1.0, 0.0]))
    return targets


def _residual(point, target):
    anchor, direction = target
    offset = point - anchor
    if direction is None:
        return offset
    unit = direction / np.linalg.norm(direction)
    return offset - (offset @ unit) * unit


def _unit(vector):
    return vector / np.linalg.norm(vector)


#: A top's neck is the shorter of its two loops besides the sleeves when it is this much shorter
#: than the other; otherwise it is the one nearer the sleeves (DiffAvatar's polo, repaired at its
#: collar: neck 106 cm, hem 102 cm).
NECK_SHORTER = 0.85


def _lateral_pair(loops):
    """Indices ``(i, j)`` of the two loops most alike in length (sleeves, armholes or legs), or None."""
    best, pair = np.inf, None
    for i in range(len(loops)):
        for j in range(i + 1, len(loops)):
            a, b = loops[i][1], loops[j][1]
            unlike = abs(a - b) / max(a, b, 1e-9)
            if unlike < best:
                best, pair = unlike, (i, j)
    return pair


def up_axis(vertices, faces, category, sleeve=None):
    """``(up (3,), sure)``: the garment's up direction in the file's frame, read off its openings
    (module docstring, "From any frame"), and whether the openings decide its sign; where they do
    not, the sign is the one nearer the file's +Y."""
    loops = boundary_loops(vertices, faces)  # longest first
    file_up = np.array([0.0, 1.0, 0.0])
    if len(loops) < 2:
        return file_up, False
    centres = np.array([vertices[half[:, 0]].mean(axis=0) for half, _ in loops])
    lengths = np.array([length for _, length in loops])
    up, sure = None, True
    if category == "pant" and len(loops) >= 3:
        legs = [1, 2]  # the waist is the longest loop, the legs the next two
        up = centres[0] - centres[legs].mean(axis=0)
    elif category == "skirt" or len(loops) == 2:
        # a skirt's waist is shorter than its hem; so is the neck of a poncho or a sleeveless top
        # made as a tube, but a strapless top's top and hem can be alike: then the sign is not sure
        short, long = int(np.argmin(lengths)), int(np.argmax(lengths))
        up = centres[short] - centres[long]
        sure = category == "skirt" or lengths[short] < 0.8 * lengths[long]
    else:
        i, j = _lateral_pair(loops)
        rest = [k for k in range(len(loops)) if k not in (i, j)]
        across = _unit(centres[i] - centres[j])
        if len(rest) >= 2:  # the neck is the shorter of the other two loops, the hem the longer
            neck, hem = sorted(rest[:2], key=lambda k: lengths[k])
            if lengths[neck] > NECK_SHORTER * lengths[hem]:  # alike (a polo's torn collar): the neck is nearer the sleeves
                sleeves = 0.5 * (centres[i] + centres[j])
                neck, hem = sorted(rest[:2], key=lambda k: np.linalg.norm(centres[k] - sleeves))
            up = centres[neck] - centres[hem]
        else:  # an open coat: its front loop runs from the hem up round the neck, the file's up tells which end
            points = vertices[loops[rest[0]][0][:, 0]]
            spread = points - points.mean(axis=0)
            spread = spread - np.outer(spread @ across, across)
            up = np.linalg.svd(spread, full_matrices=False)[2][0]  # along the front edges
            sure = False
        up = up - (up @ across) * across  # square to the line between the sleeves
    if not np.isfinite(up).all() or np.linalg.norm(up) < 1e-9:
        return file_up, False
    up = _unit(up)
    if not sure and up @ file_up < 0:
        up = -up
    return up, sure


def _levelling(up):
    """The rotation taking ``up`` to +Y by the shortest turn."""
    y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(up, y)
    sine, cosine = np.linalg.norm(axis), float(up @ y)
    if sine < 1e-12:
        return np.eye(3) if cosine > 0 else np.diag([1.0, -1.0, -1.0])
    return scipy.spatial.transform.Rotation.from_rotvec(axis / sine * np.arctan2(sine, cosine)).as_matrix()


#: A top's front is the side its neckline drops to (its lowest point, from the neck loop's
#: middle: 4-11 cm towards the front for every top of the library and DiffAvatar's T-shirt, polo,
#: dress and poncho), an open coat's the side of its front opening; a start turned the other way
#: by more than this (m) is not tried. (By the fit alone, DiffAvatar's polo was placed back to front.)
FRONT_CUE_M = 0.015


def _front_offset(vertices, loops, category):
    """How far towards +Z (m) a top's neckline drops (or an open coat's front loop lies), or
    None for a garment without such a cue (bottoms, a strapless top). ``loops``: its
    :func:`~lgnprep.garments.repair.boundary_loops` (they do not change as it turns)."""
    if category not in TOPS:
        return None
    if category == "coat" and len(loops) == 3:
        return float(vertices[loops[0][0][:, 0]][:, 2].mean() - vertices[:, 2].mean())
    if len(loops) < 4:
        return None
    neck = max(loops, key=lambda loop: vertices[loop[0][:, 0]][:, 1].mean())[0][:, 0]
    points = vertices[neck]
    return float(points[np.argmin(points[:, 1]), 2] - points[:, 2].mean())


def _anchor(named, anchor):
    """The opening that gives a start its translation: the waist of a bottom, else a coat's
    collar, a strapless top's top, or the neck."""
    return anchor or next((k for k in ("collar", "top") if k in named), "neck")


#: The scale (m) of the fit's term for cloth inside the body. Without it, a fit of cloth to
#: one distance shrank garments into the body: DiffAvatar's T-shirt to 0.82 with 18% of it
#: inside; with it 0.91 and 4%. (A garment's looseness varies, so the distance term alone
#: gains by pulling the loose parts in.)
INSIDE_M = 0.003

#: Vertices used by each start's quick fit, and its evaluations, before the best start is fitted in full.
QUICK_VERTICES, QUICK_EVALUATIONS = 400, 200


def place_on_body(vertices, faces, category, sleeve, body, name="garment", rng=None, max_inside=None):
    """The garment moved onto ``body`` (module docstring). Returns ``(vertices, fit)``.
    ``max_inside``: the largest share of the cloth inside the body that is accepted
    (default :data:`MAX_INSIDE`; a garment that the cloth simulator fits next may lie inside)."""
    rng = np.random.default_rng(0) if rng is None else rng
    centre = vertices.mean(axis=0)
    up, up_sure = up_axis(vertices, faces, category, sleeve)
    loops = boundary_loops(vertices, faces)
    tree = DistanceTree(body.vertices, body.faces)
    targets = _targets(body, category, sleeve)
    anchor = "waist" if category in ("pant", "skirt") else None
    starts = []
    for flip in ((False,) if up_sure else (False, True)):
        level = _levelling(-up if flip else up)
        levelled = (vertices - centre) @ level.T + centre
        named = openings(levelled, faces, category, sleeve)
        key = _anchor(named, anchor)
        if key not in named:
            raise LgnprepError(f"{name}: cannot place it: no {key} opening found ({len(named)} openings)")
        lateral = [k for k in ("left sleeve", "left leg") if k in named]
        if lateral:
            across = named[lateral[0]] - named[lateral[0].replace("left", "right")]
            theta0 = float(np.arctan2(across[2], across[0]))  # rotating by theta0 about +Y aligns it with +X
            turns = (theta0, theta0 + np.pi)  # the front is the side the fit finds the body on
        else:
            turns = tuple(np.radians([0.0, 90.0, 180.0, 270.0]))
        for theta in turns:
            turn = _rotation(theta) @ level
            front = _front_offset((vertices - centre) @ turn.T + centre, loops, category)
            if front is None or front > -FRONT_CUE_M:  # the neckline's drop or a coat's opening faces +Z
                starts.append(turn)
    fits = [_fit(vertices, faces, centre, start, category, sleeve, body, tree, targets, anchor, rng, quick=True)
            for start in starts]
    best = min(range(len(fits)), key=lambda k: fits[k][1])
    placed, _, report = _fit(vertices, faces, centre, starts[best], category, sleeve, body, tree, targets, anchor, rng)
    report["up_axis_in_file"] = [float(v) for v in up]
    report["starts_tried"] = len(starts)
    problems = []
    if report["median_residual_m"] > MAX_RESIDUAL_M:
        problems.append(f"the cloth lies {report['median_residual_m'] * 100:.1f} cm (median) from one distance to the "
                        f"body, above {MAX_RESIDUAL_M * 100:.0f} cm")
    if report["inside_fraction"] > (MAX_INSIDE if max_inside is None else max_inside):
        problems.append(f"{report['inside_fraction'] * 100:.0f}% of it lies inside the body")
    far = {k: v for k, v in report["openings_m"].items() if v > MAX_OPENING_M}
    if far:
        problems.append("openings far off their landmarks (" + ", ".join(f"{k} {v * 100:.1f} cm" for k, v in far.items())
                        + f"; at most {MAX_OPENING_M * 100:.0f} cm)")
    if not SCALE_RANGE[0] * 1.001 <= report["scale"] <= SCALE_RANGE[1] / 1.001:
        worst = max(report["openings_m"], key=report["openings_m"].get) if report["openings_m"] else None
        problems.append(f"the fit stopped at the scale limit {report['scale']:.2f} (allowed {SCALE_RANGE[0]}-"
                        f"{SCALE_RANGE[1]})" + (f": the {worst} opening was not found near its landmark "
                                                f"({report['openings_m'][worst] * 100:.1f} cm off)" if worst else ""))
    if problems:
        residuals_text = ", ".join(f"{k} {v * 100:.1f} cm" for k, v in report["openings_m"].items())
        raise LgnprepError(f"{name}: placed poorly on the body, refused: " + "; ".join(problems)
                           + f" (openings off their landmarks: {residuals_text}; pass --offset dx,dy,dz to place it yourself)")
    return placed, report


def _fit(vertices, faces, centre, start, category, sleeve, body, tree, targets, anchor, rng, quick=False):
    """The similarity fit from one start (a rotation about ``centre``): ``(placed vertices, cost,
    report)``. ``quick``: on :data:`QUICK_VERTICES` vertices and at most :data:`QUICK_EVALUATIONS`."""
    turned = (vertices - centre) @ start.T + centre
    named = openings(turned, faces, category, sleeve)
    key = _anchor(named, anchor)
    t0 = targets[key][0] - named[key]
    if key == "top":  # a strapless or halter top's top is on a line: start from the rough placement
        t0 = rough_offset(turned, category, body)
    fitted = turned
    if category in ("dress", "skirt"):  # a flared skirt is not at one distance from the legs: fit above the hips
        above = turned[turned[:, 1] + t0[1] > Landmarks.from_body(body).hip[:, 1].mean()]
        fitted = above if len(above) > 0.1 * len(turned) else turned
    count = min(QUICK_VERTICES if quick else FIT_VERTICES, len(fitted))
    sample = fitted[rng.choice(len(fitted), size=count, replace=False)]
    weight = np.sqrt(0.01 * len(sample))
    used = [k for k in named if k in targets]
    marks = np.array([named[k] for k in used]).reshape(-1, 3)

    def transform(params, points):
        turn = scipy.spatial.transform.Rotation.from_rotvec(params[1:4]).as_matrix()
        return np.exp(params[0]) * (points - centre) @ turn.T + centre + params[4:7]

    def residuals(params):
        distance = tree.query(transform(params, sample))[0]
        moved = transform(params, marks)
        landmark = [weight * _residual(point, targets[k]) for point, k in zip(moved, used)]
        return np.concatenate([(distance - params[7]) / 0.01, np.minimum(distance, 0.0) / INSIDE_M]
                              + [r / 0.01 for r in landmark])

    initial = np.array([0.0, 0.0, 0.0, 0.0, *t0, 0.02])
    # the scale is bounded: a free fit can shrink the garment towards nothing (a poncho did: 0.00)
    low = [np.log(SCALE_RANGE[0])] + [-np.inf] * 7
    high = [np.log(SCALE_RANGE[1])] + [np.inf] * 7
    fit = scipy.optimize.least_squares(residuals, initial, loss="soft_l1", f_scale=1.0, bounds=(low, high),
                                       x_scale=[0.05, 0.1, 0.1, 0.1, 0.05, 0.05, 0.05, 0.01],
                                       max_nfev=QUICK_EVALUATIONS if quick else None)
    cost = float(fit.cost) / len(sample)
    if quick:
        return None, cost, None
    rotation = scipy.spatial.transform.Rotation.from_rotvec(fit.x[1:4]).as_matrix() @ start
    placed = np.exp(fit.x[0]) * (vertices - centre) @ rotation.T + centre + fit.x[4:7]
    distance = tree.query(placed)[0]
    if category in ("dress", "skirt"):  # the residual where the fit held it: above the hips, as fitted
        region = placed[:, 1] > Landmarks.from_body(body).hip[:, 1].mean()
        residual = distance[region] if region.sum() > 0.1 * len(placed) else distance
    else:
        residual = distance
    moved = transform(fit.x, marks)
    report = {
        "scale": float(np.exp(fit.x[0])),
        "rotation": [[float(v) for v in row] for row in rotation],
        "rotation_deg": float(np.degrees(np.arctan2(rotation[0, 2], rotation[0, 0]))),
        "tilt_deg": float(np.degrees(np.arccos(np.clip(rotation[1, 1], -1.0, 1.0)))),
        "translation_m": [float(v) for v in fit.x[4:7]], "rotation_centre_m": [float(v) for v in centre],
        "looseness_m": float(fit.x[7]), "median_residual_m": float(np.median(np.abs(residual - fit.x[7]))),
        "inside_fraction": float(np.mean(distance < 0)), "median_gap_m": float(np.median(distance)),
        "openings_m": {k: float(np.linalg.norm(_residual(point, targets[k]))) for point, k in zip(moved, used)},
    }
    return placed, cost, report


def unplace(vertices, fit):
    """The inverse of a placement: vertices back where the file had them (a garment.yaml's
    ``placement`` from before tilts were fitted holds only ``rotation_deg``, about +Y)."""
    centre = np.array(fit["rotation_centre_m"])
    moved = vertices - centre - np.array(fit["translation_m"])
    rotation = np.array(fit["rotation"]) if "rotation" in fit else _rotation(np.radians(fit["rotation_deg"]))
    return moved @ rotation / fit["scale"] + centre
