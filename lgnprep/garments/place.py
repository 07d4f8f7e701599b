"""Placing an imported garment on the body by itself (``garments import --place auto``).

A garment made on another body sits wherever its file puts it. It is moved by a similarity
transform — scale, rotation about the vertical axis, translation — in two steps:

1. **Openings to landmarks.** The garment's boundary loops are named by where they are (tops:
   the neck is the highest loop, the sleeves or armholes the two most lateral ones; pants: the
   waist the highest, the legs the two lowest; skirts: waist and hem). The line between the two
   lateral openings gives the rotation about +Y (the one within 90 degrees of the file's), the
   neck (tops) or waist (bottoms) the translation, onto the body's neck or waist.
2. **Cloth to body.** The transform is refined so that the cloth lies at one distance from the
   body: robust least squares (soft-L1, 1 cm scale) of ``d_body(x) - delta`` over the garment's
   vertices, ``delta`` a free parameter (the garment's looseness), plus the openings' distances
   to their landmarks (neck or waist point, the sleeve ends on the arm's bone line, the legs on
   the leg's), weighted as much as 1% of the vertices each.

The fit is reported (scale, rotation, translation, ``delta``, the median distance residual,
the share of the cloth inside the body, each opening's residual); a poor fit is refused with
those numbers. The intersection correction of ``lgnprep combine`` removes what still crosses.
"""

import numpy as np
import scipy.optimize

from lgnprep.errors import LgnprepError
from lgnprep.garments.repair import boundary_loops
from lgnprep.garments.synth import Landmarks
from lgnprep.geometry.sdf import signed_distance

#: Refused above these: median |d_body - delta| (m), share of vertices inside the body, scale change.
MAX_RESIDUAL_M = 0.03
MAX_INSIDE = 0.35
SCALE_RANGE = (0.7, 1.4)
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


def openings(vertices, faces, category, sleeve=None):
    """``{name: centroid (3,)}`` of the garment's openings, named by their positions. A sleeveless
    top with fewer than 4 openings (strapless, halter) names only its highest, ``top``."""
    loops = [vertices[half[:, 0]].mean(axis=0) for half, _ in boundary_loops(vertices, faces)]
    if len(loops) < 2:
        return {}
    centres = np.array(loops)
    order = np.argsort(centres[:, 1])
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
    targets = {"neck": (marks.neck, None), "waist": (waist, None), "top": (marks.neck, np.array([0.0, 1.0, 0.0]))}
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


def place_on_body(vertices, faces, category, sleeve, body, name="garment", rng=None):
    """The garment moved onto ``body`` (module docstring). Returns ``(vertices, fit)``."""
    rng = np.random.default_rng(0) if rng is None else rng
    named = openings(vertices, faces, category, sleeve)
    targets = _targets(body, category, sleeve)
    anchor = "waist" if category in ("pant", "skirt") else "top" if "top" in named else "neck"
    if anchor not in named:
        raise LgnprepError(f"{name}: cannot place it: no {anchor} opening found ({len(named)} openings)")
    centre = vertices.mean(axis=0)
    theta0 = 0.0
    lateral = [k for k in ("left sleeve", "left leg") if k in named]
    if lateral:
        right = lateral[0].replace("left", "right")
        across = named[lateral[0]] - named[right]
        theta0 = float(np.arctan2(across[2], across[0]))  # rotating by theta0 about +Y aligns it with +X
    start = _rotation(theta0) @ (named[anchor] - centre) + centre
    t0 = targets[anchor][0] - start
    if targets[anchor][1] is not None:  # a line (strapless, halter): start from the rough placement
        t0 = rough_offset(vertices, category, body)
    fitted = vertices
    if category in ("dress", "skirt"):  # a flared skirt is not at one distance from the legs: fit above the hips
        start_y = _rotation(theta0)[1] @ (vertices - centre).T + centre[1] + t0[1]
        above = vertices[start_y > Landmarks.from_body(body).hip[:, 1].mean()]
        fitted = above if len(above) > 0.1 * len(vertices) else vertices
    subset = rng.choice(len(fitted), size=min(FIT_VERTICES, len(fitted)), replace=False)
    sample = fitted[subset]
    weight = np.sqrt(0.01 * len(sample))
    used = [k for k in named if k in targets]

    def transform(params, points):
        log_scale, theta, tx, ty, tz = params[:5]
        return np.exp(log_scale) * (points - centre) @ _rotation(theta).T + centre + np.array([tx, ty, tz])

    def residuals(params):
        moved = transform(params, sample)
        distance = signed_distance(body.vertices, body.faces, moved)
        landmark = [weight * _residual(transform(params, named[k][None])[0], targets[k]) for k in used]
        return np.concatenate([(distance - params[5]) / 0.01] + [r / 0.01 for r in landmark])

    initial = np.array([0.0, theta0, *t0, 0.02])
    # the scale is bounded: a free fit can shrink the garment towards nothing (a poncho did: 0.00)
    low = [np.log(SCALE_RANGE[0]), -np.inf, -np.inf, -np.inf, -np.inf, -np.inf]
    high = [np.log(SCALE_RANGE[1]), np.inf, np.inf, np.inf, np.inf, np.inf]
    fit = scipy.optimize.least_squares(residuals, initial, loss="soft_l1", f_scale=1.0, bounds=(low, high),
                                       x_scale=[0.05, 0.1, 0.05, 0.05, 0.05, 0.01])
    placed = transform(fit.x, vertices)
    distance = signed_distance(body.vertices, body.faces, placed)
    report = {
        "scale": float(np.exp(fit.x[0])), "rotation_deg": float(np.degrees(fit.x[1])),
        "translation_m": [float(v) for v in fit.x[2:5]], "rotation_centre_m": [float(v) for v in centre],
        "looseness_m": float(fit.x[5]), "median_residual_m": float(np.median(np.abs(distance - fit.x[5]))),
        "inside_fraction": float(np.mean(distance < 0)), "median_gap_m": float(np.median(distance)),
        "openings_m": {k: float(np.linalg.norm(_residual(transform(fit.x, named[k][None])[0], targets[k])))
                       for k in used},
    }
    problems = []
    if report["median_residual_m"] > MAX_RESIDUAL_M:
        problems.append(f"the cloth lies {report['median_residual_m'] * 100:.1f} cm (median) from one distance to the "
                        f"body, above {MAX_RESIDUAL_M * 100:.0f} cm")
    if report["inside_fraction"] > MAX_INSIDE:
        problems.append(f"{report['inside_fraction'] * 100:.0f}% of it lies inside the body")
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


def unplace(vertices, fit):
    """The inverse of a placement: vertices back where the file had them."""
    centre = np.array(fit["rotation_centre_m"])
    moved = vertices - centre - np.array(fit["translation_m"])
    return moved @ _rotation(np.radians(fit["rotation_deg"])) / fit["scale"] + centre
