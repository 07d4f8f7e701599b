"""Procedural garments: offset surfaces of the body, cut open by planes across the bones.

A garment is the level set ``d(p) = 0`` of ``d = min(d_body - looseness, d_hull)``, where
``d_body`` is the body's signed distance and ``d_hull`` (skirts, dresses and coats) a flared
elliptic cone hanging from the hips so the cloth spans both legs. Marching cubes gives a
closed 2-manifold at least ``looseness`` away from the body; planes across the bones (neck,
sleeves or armholes, hem, waist, leg hems) cut it open, each only within a ball around its
bone so that no other part of the body is touched, and the piece that holds the torso (or
pelvis) is kept. A coat is opened down its front midline by a slab.

Parameters are drawn from a seeded generator; the same body, variant and seed give the same
bytes.
"""

from dataclasses import dataclass

import igl
import numpy as np

from lgnprep.categories import EXPECTED_LOOPS, SLEEVED
from lgnprep.errors import LgnprepError
from lgnprep.geometry.topology import face_components, mesh_topology
from lgnprep.geometry.triangles import self_intersecting_faces
from lgnprep.io.mesh import clean_mesh

MAX_CUT_ATTEMPTS = 8

#: Pose garments are made in (arms horizontal, clear of the torso).
MAKING_POSE = "t_pose"


@dataclass
class Landmarks:
    """Joint positions (metres, lgnprep frame) the cuts are placed by."""

    neck: np.ndarray
    shoulder: np.ndarray  # (2, 3): left (+X), right
    elbow: np.ndarray
    wrist: np.ndarray
    hip: np.ndarray
    knee: np.ndarray
    ankle: np.ndarray
    waist_y: float
    crotch_y: float

    @classmethod
    def from_body(cls, body):
        labels = body.bone_labels
        heads = body.bone_heads

        def pair(name):
            return np.stack([heads[labels.index(f"{name}.L")], heads[labels.index(f"{name}.R")]])

        near_midline = np.abs(body.vertices[:, 0]) < 0.012
        below_hips = body.vertices[:, 1] < heads[labels.index("upperleg01.L")][1]
        crotch_y = float(body.vertices[near_midline & below_hips, 1].max())
        return cls(
            neck=heads[labels.index("neck01")],
            shoulder=pair("upperarm01"),
            elbow=pair("lowerarm01"),
            wrist=pair("wrist"),
            hip=pair("upperleg01"),
            knee=pair("lowerleg01"),
            ankle=pair("foot"),
            waist_y=float(heads[labels.index("spine03")][1]),
            crotch_y=crotch_y,
        )


def _grid(lo, hi, spacing):
    """Grid nodes, x fastest (libigl's order), offset off round numbers (no node on a surface)."""
    lo = np.asarray(lo) + np.array([0.313, 0.271, 0.227]) * spacing
    shape = np.ceil((np.asarray(hi) - lo) / spacing).astype(int) + 1
    axes = [lo[d] + spacing * np.arange(shape[d]) for d in range(3)]
    z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    return np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1), shape


class BodyDistance:
    """The body's signed distance on a grid, computed once and shared by every garment."""

    def __init__(self, body, spacing=0.01, margin=0.12):
        lo = body.vertices.min(axis=0) - margin
        hi = body.vertices.max(axis=0) + margin
        self.points, self.shape = _grid(lo, hi, spacing)
        self.spacing = spacing
        sdf, _, _, _ = igl.signed_distance(
            self.points, body.vertices, body.faces,
            igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL,
        )
        self.values = np.asarray(sdf, dtype=np.float64)


def _hull_distance(points, y_top, half_width, half_depth, centre_z, flare):
    """Approximate signed distance to an elliptic cone widening below ``y_top`` (open top)."""
    drop = np.maximum(y_top - points[:, 1], 0.0)
    a = half_width + drop * np.tan(flare)
    b = half_depth + drop * np.tan(flare) * 0.8
    radial = np.sqrt((points[:, 0] / a) ** 2 + ((points[:, 2] - centre_z) / b) ** 2)
    inside_slab = (radial - 1.0) * np.minimum(a, b)
    return np.maximum(inside_slab, points[:, 1] - y_top)


def _cut(vertices, faces, point, normal, radius, clearance):
    """Keep what lies on the side ``normal`` points to, but only within ``radius`` of ``point``.

    Vertices within ``clearance`` of the plane are first pushed off it, so the exact cut makes
    no sliver triangles.
    """
    import trimesh

    normal = np.asarray(normal, dtype=float)
    normal = normal / np.linalg.norm(normal)
    vertices = vertices.copy()
    near_vertex = np.linalg.norm(vertices - point, axis=1) < radius
    distance = (vertices - point) @ normal
    close = near_vertex & (np.abs(distance) < clearance)
    push = np.where(distance[close] >= 0, clearance, -clearance) - distance[close]
    vertices[close] += push[:, None] * normal
    near_face = near_vertex[faces].any(axis=1)
    near_v, near_f, _ = trimesh.intersections.slice_faces_plane(
        vertices, faces[near_face], plane_normal=normal, plane_origin=point
    )
    merged_v = np.concatenate([vertices, near_v])
    merged_f = np.concatenate([faces[~near_face], np.asarray(near_f) + len(vertices)])
    merged_v, merged_f, _ = clean_mesh(merged_v, merged_f, "garment cut", merge_tolerance=1e-9)
    return merged_v, merged_f


def _split(vertices, faces, point, normal, near, clearance):
    """The faces ``near`` (bool per face) split along the plane through ``point`` with
    ``normal`` (both sides kept; vertices within ``clearance`` of it pushed off first so that no
    sliver is made), the other faces as they are."""
    import trimesh

    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    vertices = vertices.copy()
    touched = np.zeros(len(vertices), bool)
    touched[faces[near].ravel()] = True
    distance = (vertices - point) @ normal
    close = touched & (np.abs(distance) < clearance)
    vertices[close] += (np.where(distance[close] >= 0, clearance, -clearance) - distance[close])[:, None] * normal
    parts_v, parts_f, offset = [vertices], [faces[~near]], len(vertices)
    for sign in (1.0, -1.0):
        v, f = trimesh.intersections.slice_faces_plane(vertices, faces[near], plane_normal=sign * normal,
                                                       plane_origin=point)[:2]
        parts_v.append(np.asarray(v))
        parts_f.append(np.asarray(f, dtype=np.int64) + offset)
        offset += len(v)
    merged_v, merged_f, _ = clean_mesh(np.concatenate(parts_v), np.concatenate(parts_f), "garment cut",
                                       merge_tolerance=1e-9)
    return merged_v, merged_f


def _cut_corner(vertices, faces, planes, clearance):
    """Remove the region on the positive side of every plane in ``planes`` (``[(point,
    normal), ...]``): a corner of space, e.g. a sleeveless top's arm beyond its armhole and
    above its armpit, cut along both faces of the corner."""
    for point, normal in planes:  # every face crossing a plane is split (a partial split leaves cracks)
        unit = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        side = (vertices - point) @ unit
        crossing = (side[faces].min(axis=1) < clearance) & (side[faces].max(axis=1) > -clearance)
        if crossing.any():
            vertices, faces = _split(vertices, faces, point, unit, crossing, clearance)
    centres = vertices[faces].mean(axis=1)
    inside = np.ones(len(faces), bool)
    for point, normal in planes:
        inside &= (centres - point) @ np.asarray(normal, float) > 0
    faces = faces[~inside]
    used = np.unique(faces)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[faces]


#: The neck cut acts within this radius (m) of the neck, plus this share of a cloth garment's
#: looseness (``cut_reach``): around a loose garment the shell over the neck and the shoulders
#: is wider, and a cut that stops short leaves a slit, the garment a hood (every draw of the seed-0
#: loose long shirt, at 8 cm). Not for sleeveless tops: their wider ball cut through the straps.
NECK_BALL, NECK_REACH = 0.16, 0.5
#: A sleeveless top's armhole reaches this share of the upper arm's length below the shoulder
#: joint (about the armpit), plus half the looseness and its seeded ``armhole_drop``.
ARMHOLE_DEPTH = 0.4


def _armhole(shoulder, elbow, params):
    """The corner a sleeveless top's armhole removes: beyond the plane across the arm
    ``armhole_offset`` out from the shoulder joint, and above the armpit. Below the armpit the
    side of the garment goes on down whole, however loose: a plane cut limited to a ball used
    to leave flaps of it hanging under the arm."""
    axis = (elbow - shoulder) / np.linalg.norm(elbow - shoulder)
    depth = (ARMHOLE_DEPTH * np.linalg.norm(elbow - shoulder) + 0.5 * params["looseness"]
             + params.get("armhole_drop", 0.0))
    return [(shoulder + params.get("armhole_offset", 0.02) * axis, axis),
            (shoulder - np.array([0.0, depth, 0.0]), np.array([0.0, 1.0, 0.0]))]


def _limb_cut(start, end, fraction, radius):
    """A cut across the bone from joint ``start`` to joint ``end``, ``fraction`` of the way
    along, keeping the side towards ``start``: ``(point, normal, radius)``."""
    axis = end - start
    return start + fraction * axis, -axis, radius


def _keep_component_near(vertices, faces, point):
    labels = face_components(faces)
    centres = vertices[faces].mean(axis=1)
    nearest = labels[np.argmin(np.linalg.norm(centres - point, axis=1))]
    faces = faces[labels == nearest]
    used = np.unique(faces)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[faces]


#: A long sleeve ends this far along the forearm, a long pant leg this far along the shin, and a
#: skirt's or pant's waist this high above the natural waist (m): the names tell the truth (issue
#: 40: the cuff and the hem within 3 cm of the wrist and the ankle, the waist within 3 cm). Not
#: at the joint itself: cut at the wrist, a loose coat's shell kept the left fingertips wrapped
#: (winding 0.86) and a seed-5 library lost its long coat in 5 draws.
LONG_SLEEVE_FRACTION = (0.93, 0.98)
LONG_LEG_FRACTION = (0.94, 0.98)
WAIST_ABOVE = (-0.03, 0.02)
_WAIST_DRAW = (-0.04, 0.02)

#: Looseness ranges per category (m): fitted to loose (docs/garments.md).
LOOSENESS = {"shirt": (0.005, 0.04), "coat": (0.02, 0.08), "dress": (0.008, 0.04), "pant": (0.005, 0.03),
             "skirt": (0.01, 0.04)}
#: Wrinkle amplitude as a fraction of the looseness: the cloth stays at least 40% of it off the body.
WRINKLE_FRACTION = (0.2, 0.6)
#: Waves summed for the band-limited wrinkle field.
WAVES = 24


#: Looseness ranges of cloth garments (m): a draped garment rests on the shoulders or the waist
#: and hangs, so it may start looser (docs/garments.md).
CLOTH_LOOSENESS = {"shirt": (0.008, 0.09), "coat": (0.01, 0.085), "dress": (0.015, 0.07), "pant": (0.01, 0.04),
                   "skirt": (0.015, 0.07)}


def sample_parameters(category, variant, rng, looseness=None, stratum=None):
    """Seeded shape parameters of one garment (metres and radians): looseness over the
    category's range, lengths from cropped to long, sleeve lengths continuous within their
    class, the neckline's drop and tilt, the flare of skirts and dresses, wrinkles. ``stratum``
    ``(k, n)``: the looseness is drawn from the k-th of n equal parts of its range."""
    p = {"category": category, "variant": variant}
    low, high = (looseness or LOOSENESS)[category]
    u = rng.uniform()
    if stratum is not None:  # the k-th of n strata of the range: a library's garments of a category spread over it
        k, n = stratum
        u = (k + u) / n
    p["looseness"] = low + (high - low) * u
    if category in SLEEVED:
        p["neck_drop"] = rng.uniform(0.0, 0.05)
        p["neck_tilt"] = np.radians(rng.uniform(0.0, 25.0))  # the front of the neckline lower
        # short: of the upper arm (shoulder to elbow); long: of the forearm (elbow to wrist), the
        # cuff 0.5-2 cm short of the wrist (a 25-30 cm forearm), as a long sleeve's name says
        p["sleeve_fraction"] = {"none": 0.0, "short": rng.uniform(0.15, 0.85),
                                "long": rng.uniform(LONG_SLEEVE_FRACTION[0], LONG_SLEEVE_FRACTION[1])}[variant]
        p["armhole_offset"] = rng.uniform(0.01, 0.04) if variant == "none" else 0.0
        if variant == "none":
            p["armhole_drop"] = rng.uniform(0.0, 0.04)
    if category == "shirt":
        # a long tunic to hip length: the hem stays >= 3 cm inside any pant's waist (tucked outfits)
        p["hem_above_crotch"] = rng.uniform(-0.08, 0.08)
    if category in ("dress", "skirt", "coat"):
        p["flare"] = np.radians(rng.uniform(4.0, 20.0))
        p["hem_above_knee"] = {"dress": rng.uniform(-0.3, 0.15), "skirt": rng.uniform(-0.25, 0.2),
                               "coat": rng.uniform(-0.05, 0.3)}[category]
    if category == "coat":
        p["slit_half_width"] = rng.uniform(0.02, 0.035)
    if category in ("pant", "skirt"):
        # relative to the natural waist (spine03) height; drawn as before 2026-12-21 (so a library
        # keeps its garments) and raised to WAIST_ABOVE's lowest where it fell below it
        p["waist_above"] = max(WAIST_ABOVE[0], rng.uniform(*_WAIST_DRAW))
    if category == "pant":
        # long: of the shin (knee to ankle), the hem 1-3 cm above the ankle (a 40-45 cm shin);
        # short: along the thigh towards the knee
        p["leg_fraction"] = {"long": rng.uniform(LONG_LEG_FRACTION[0], LONG_LEG_FRACTION[1]),
                             "short": rng.uniform(0.3, 0.95)}[variant]
    p["wrinkle_amplitude"] = rng.uniform(*WRINKLE_FRACTION)  # x looseness
    p["wrinkle_wavelength"] = rng.uniform(0.04, 0.09)
    p["wrinkle_seed"] = int(rng.integers(2 ** 31))
    return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in p.items()}


def _waves(points, rng, count, wavelength, directions=None):
    """Band-limited noise in about [-1, 1]: ``count`` plane waves of one wavelength, random
    phases, directions uniform (or the given unit rows)."""
    if directions is None:
        directions = rng.normal(size=(count, 3))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    phases = rng.uniform(0, 2 * np.pi, len(directions))
    scale = 2 * np.pi / (wavelength * rng.uniform(0.8, 1.25, len(directions)))
    values = np.zeros(len(points))
    for direction, phase, k in zip(directions, phases, scale):
        values += np.sin(points @ direction * k + phase)
    return values * np.sqrt(2.0 / len(directions))


def wrinkles(points, params, marks, spacing):
    """The wrinkle displacement (m, outwards) at grid ``points``: band-limited folds everywhere,
    vertical flutes growing towards the hem of skirts, dresses and coats (gravity), compression
    rings at the elbows of long sleeves and the knees of long pants. Its amplitude stays below
    ``WRINKLE_FRACTION[1]`` of the looseness."""
    rng = np.random.default_rng(params["wrinkle_seed"])
    looseness = params["looseness"]
    amplitude = params["wrinkle_amplitude"] * looseness
    wavelength = max(params["wrinkle_wavelength"], 3 * spacing)
    field = 0.5 * _waves(points, rng, WAVES, wavelength)
    category, variant = params["category"], params["variant"]
    if category in ("dress", "skirt", "coat"):
        hem_y = float(marks.knee[:, 1].mean()) + params["hem_above_knee"]
        angles = rng.uniform(0, np.pi, WAVES // 2)
        flutes = _waves(points, rng, WAVES // 2, 1.5 * wavelength,
                        np.stack([np.cos(angles), np.zeros_like(angles), np.sin(angles)], axis=1))
        ramp = np.clip((hem_y + 0.3 - points[:, 1]) / 0.3, 0, 1)  # 30 cm above the hem to the hem
        field = (1 - 0.5 * ramp) * field + 0.5 * ramp * flutes
    joints = []
    if category in SLEEVED and variant == "long":
        joints = [(marks.elbow[k], marks.wrist[k] - marks.shoulder[k]) for k in range(2)]
    if category == "pant" and variant == "long":
        joints = [(marks.knee[k], marks.ankle[k] - marks.hip[k]) for k in range(2)]
    for joint, axis in joints:
        axis = axis / np.linalg.norm(axis)
        along = (points - joint) @ axis
        envelope = np.exp(-0.5 * (np.linalg.norm(points - joint, axis=1) / 0.07) ** 2)
        rings = np.sin(2 * np.pi * along / max(0.7 * wavelength, 3 * spacing) + rng.uniform(0, 2 * np.pi))
        field = (1 - envelope) * field + envelope * rings
    return amplitude * np.clip(field, -1, 1)


def synthesize(body, distance, params):
    """One garment on ``body`` from :func:`sample_parameters`' ``params``.

    The body should stand in the T-pose (:data:`MAKING_POSE`): its arms are then clear of the
    torso, so sleeve, neck and hem cuts each cross one tube of cloth.

    Returns
    -------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    """
    category, variant = params["category"], params["variant"]
    marks = Landmarks.from_body(body)
    points = distance.points
    folds = wrinkles(points, params, marks, distance.spacing) if params.get("wrinkle_amplitude") else 0.0
    field = distance.values - params["looseness"] - folds
    if category in ("dress", "skirt", "coat"):
        near_hips = (np.abs(body.vertices[:, 1] - marks.hip[0, 1]) < 0.03) & (
            np.abs(body.vertices[:, 0]) < 0.3
        )
        half_width = 0.92 * np.abs(body.vertices[near_hips, 0]).max() + params["looseness"]
        zs = body.vertices[near_hips, 2]
        half_depth = 0.92 * (zs.max() - zs.min()) / 2 + params["looseness"]
        hull = _hull_distance(
            points, marks.hip[0, 1], half_width, half_depth, (zs.max() + zs.min()) / 2, params["flare"]
        )
        field = np.minimum(field, hull - folds)
    # Nodes closer to the surface than a twentieth of a cell would give marching cubes sliver
    # triangles: they are moved off it (the surface moves by at most that much there).
    margin = 0.05 * distance.spacing
    near = np.abs(field) < margin
    field[near] = np.where(field[near] < 0, -margin, margin)
    vertices, faces, _ = igl.marching_cubes(field, points, *distance.shape, 0.0)
    vertices, faces = np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
    if np.einsum("ij,ij->i", vertices[faces[:, 0]], np.cross(vertices[faces[:, 1]], vertices[faces[:, 2]])).sum() < 0:
        faces = faces[:, ::-1]
    clearance = 0.25 * distance.spacing
    # a loose sleeve or leg is wider than the default ball of its cut: cloth cuts reach further
    reach = params.get("cut_reach", 0.0)
    cuts, corners = [], []
    up = np.array([0.0, 1.0, 0.0])
    torso_centre = np.array([0.0, (marks.waist_y + marks.neck[1]) / 2, marks.neck[2]])
    if category in SLEEVED:
        neck = marks.neck - up * params["neck_drop"]
        tilt = params.get("neck_tilt", 0.0)  # the plane turned about +X: its front lower
        neck_ball = NECK_BALL + (NECK_REACH * reach if params["sleeve_fraction"] > 0 else 0.0)
        cuts.append((neck, -(np.cos(tilt) * up + np.sin(tilt) * np.array([0.0, 0.0, 1.0])), neck_ball))
        for side in range(2):
            shoulder, elbow, wrist = marks.shoulder[side], marks.elbow[side], marks.wrist[side]
            if params["sleeve_fraction"] == 0.0:  # armhole: out from the shoulder joint, down to the armpit
                corners.append(_armhole(shoulder, elbow, params))
            elif variant == "short":
                cuts.append(_limb_cut(shoulder, elbow, params["sleeve_fraction"], 0.13 + 0.5 * reach))
            else:
                cuts.append(_limb_cut(elbow, wrist, params["sleeve_fraction"], 0.13 + reach))
    if category == "shirt":
        hem = np.array([0.0, marks.crotch_y + params["hem_above_crotch"], marks.neck[2]])
        cuts.append((hem, up, 0.3))
    if category in ("dress", "skirt", "coat"):
        hem_y = float(marks.knee[:, 1].mean()) + params["hem_above_knee"]
        cuts.append((np.array([0.0, hem_y, 0.0]), up, 0.6))
    if category in ("pant", "skirt"):
        waist = np.array([0.0, marks.waist_y + params["waist_above"], marks.neck[2]])
        cuts.append((waist, -up, 0.3))
        torso_centre = np.array([0.0, marks.hip[0, 1], 0.0])
    if category == "pant":
        for side in range(2):
            knee, ankle, hip = marks.knee[side], marks.ankle[side], marks.hip[side]
            if variant == "long":
                cuts.append(_limb_cut(knee, ankle, params["leg_fraction"], 0.16 + reach))
            else:
                cuts.append(_limb_cut(hip, knee, params["leg_fraction"], 0.16 + reach))
    closed = (vertices, faces)
    # An exact plane cut can fold a triangle over its neighbour where the plane grazes the
    # cloth; the cuts are then redone with every plane moved by a fraction of a cell.
    for attempt in range(MAX_CUT_ATTEMPTS):
        shift = attempt * 0.17 * distance.spacing
        vertices, faces = closed
        for point, normal, radius in cuts:
            unit = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
            vertices, faces = _cut(vertices, faces, point - shift * unit, normal, radius, clearance)
        for planes in corners:
            vertices, faces = _cut_corner(vertices, faces, [(q - shift * n, n) for q, n in planes], clearance)
        if category == "coat":
            vertices, faces = _open_front(vertices, faces, params["slit_half_width"] + shift, marks, clearance)
        vertices, faces = _keep_component_near(vertices, faces, torso_centre)
        if self_intersecting_faces(vertices, faces) == 0:
            return vertices, faces
    raise LgnprepError(
        f"{category} {variant}: the cut garment still intersects itself after "
        f"{MAX_CUT_ATTEMPTS} attempts"
    )


def _open_front(vertices, faces, half_width, marks, clearance):
    """Remove a vertical slab ``|x| < half_width`` from the front half of a coat."""
    import trimesh

    centres = vertices[faces].mean(axis=1)
    front_z = marks.neck[2]
    front = (centres[:, 2] > front_z) & (np.abs(centres[:, 0]) < 4 * half_width)
    keep_v = vertices.copy()
    near = np.unique(faces[front])
    for sign in (1.0, -1.0):
        d = sign * keep_v[near, 0] - half_width
        close = np.abs(d) < clearance
        keep_v[near[close], 0] += sign * (np.where(d[close] >= 0, clearance, -clearance) - d[close])
    parts_v, parts_f = [keep_v], [faces[~front]]
    offset = len(keep_v)
    for sign in (1.0, -1.0):
        v, f, _ = trimesh.intersections.slice_faces_plane(
            keep_v, faces[front], plane_normal=[sign, 0.0, 0.0], plane_origin=[sign * half_width, 0, 0]
        )
        parts_v.append(v)
        parts_f.append(np.asarray(f) + offset)
        offset += len(v)
    merged_v, merged_f, _ = clean_mesh(
        np.concatenate(parts_v), np.concatenate(parts_f), "coat slit", merge_tolerance=1e-9
    )
    return merged_v, merged_f


def extremity_points(body, marks, category, variant):
    """``{name: point}``: the parts of the body a garment of this kind leaves out: the top of
    the head and the fingertips always, the toes, and for a sleeveless top the upper arm."""
    v = body.vertices
    points = {"top of the head": v[np.argmax(v[:, 1])], "left fingertips": v[np.argmax(v[:, 0])],
              "right fingertips": v[np.argmin(v[:, 0])]}
    for side, name in ((v[:, 0] > 0, "left toes"), (v[:, 0] < 0, "right toes")):
        low = v[side][v[side][:, 1] < v[:, 1].min() + 0.03]
        points[name] = low[np.argmax(low[:, 2])]
    if category in SLEEVED and variant == "none":
        for k, name in enumerate(("left upper arm", "right upper arm")):
            points[name] = marks.shoulder[k] + 0.5 * (marks.elbow[k] - marks.shoulder[k])
    return points


def check_extremities(vertices, faces, body, category, variant, name="garment"):
    """Raise when a part of the body the garment must leave out lies inside it (its winding
    number there above 0.5): a cut that did not go all the way round leaves a slit instead of
    an opening, and the head (or a hand) stays wrapped, e.g. a dress drawn as a hood."""
    marks = Landmarks.from_body(body)
    parts = extremity_points(body, marks, category, variant)
    winding = np.asarray(igl.winding_number(np.asarray(vertices, np.float64), np.asarray(faces, np.int64),
                                            np.asarray(list(parts.values()), np.float64)))
    wrapped = [f"the {part} (winding number {w:.2f})" for part, w in zip(parts, winding) if w > 0.5]
    if wrapped:
        raise LgnprepError(f"{name}: the garment wraps " + ", ".join(wrapped)
                           + ": a cut did not open it all the way round")


def check_garment(vertices, faces, category, name="garment"):
    """Raise unless the mesh is an open 2-manifold with the loops its category implies."""
    t = mesh_topology(faces, len(vertices))
    expected = EXPECTED_LOOPS[category]
    problems = []
    if t.non_manifold_edges or t.inconsistent_edges:
        problems.append(f"{t.non_manifold_edges} non-manifold, {t.inconsistent_edges} flipped edges")
    if t.boundary_loops != expected:
        problems.append(f"{t.boundary_loops} boundary loops (a {category} has {expected})")
    if t.components != 1:
        problems.append(f"{t.components} components")
    if problems:
        raise LgnprepError(f"{name}: " + "; ".join(problems))
    return t
