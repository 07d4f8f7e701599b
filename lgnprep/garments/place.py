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


def openings(vertices, faces, category):
    """``{name: centroid (3,)}`` of the garment's openings, named by their positions."""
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
    targets = {"neck": (marks.neck, None), "waist": (waist, None)}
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
    named = openings(vertices, faces, category)
    targets = _targets(body, category, sleeve)
    anchor = "waist" if category in ("pant", "skirt") else "neck"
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
    subset = rng.choice(len(vertices), size=min(FIT_VERTICES, len(vertices)), replace=False)
    sample = vertices[subset]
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
