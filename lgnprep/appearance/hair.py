"""Procedural hair on the body: a shell over the scalp, posed rigidly with the head.

The hair is the solid ``d_body < thickness`` above a hairline (the forehead at the front, the
nape at the back, blended across the head): marching cubes of ``max(d_body - t, h(z) - y)`` on a
grid around the head of the body in its rest pose. It is drawn in the renders (its own
segmentation label, PGN style) and belongs to the body's masks, as the official body mask is the
person's whole silhouette; the body's SDF stays that of the skin.
"""

import colorsys

import igl
import numpy as np

from lgnprep.geometry.sdf import signed_distance

#: Styles: shell thickness (m) and how far below the head joint the hair reaches at the back (m).
STYLES = {"buzz": (0.004, 0.0), "short": (0.012, 0.01), "medium": (0.022, 0.035)}
#: Hair colours (HSV ranges of hue, saturation, value): black, brown, auburn, blond, grey.
COLOURS = ((0.06, 0.08, 0.3, 0.6, 0.04, 0.12), (0.05, 0.09, 0.4, 0.7, 0.12, 0.35),
           (0.02, 0.05, 0.55, 0.8, 0.3, 0.5), (0.1, 0.14, 0.3, 0.6, 0.55, 0.85), (0.0, 1.0, 0.0, 0.08, 0.55, 0.85))
GRID_M = 0.006


def hair_bound(style):
    """How far (m) any vertex of a hair of ``style`` may lie from the skin, in every pose: its
    thickness plus its nape drop, plus half a grid cell for the marching cubes."""
    thickness, nape_drop = STYLES[style]
    return thickness + nape_drop + GRID_M / 2


def sample_hair(rng):
    """Hair parameters: ``{"style", "rgb"}``."""
    style = list(STYLES)[rng.integers(len(STYLES))]
    h0, h1, s0, s1, v0, v1 = COLOURS[rng.integers(len(COLOURS))]
    rgb = colorsys.hsv_to_rgb(rng.uniform(h0, h1) % 1.0, rng.uniform(s0, s1), rng.uniform(v0, v1))
    return {"style": style, "rgb": [float(c) for c in rgb]}


def hair_mesh(rest_body, style):
    """``(vertices, faces)`` of the hair on the body in its rest pose.

    Built on ``rest_body.vertices`` (the rest pose, where its bone heads are), never on
    ``rest_body.rest_vertices`` (anny's bind shape, whose head lies elsewhere: hair built there
    floated up to 21 cm off the head)."""
    thickness, nape_drop = STYLES[style]
    labels, heads = rest_body.bone_labels, rest_body.bone_heads
    head = heads[labels.index("head")]
    eyes = (heads[labels.index("eye.L")] + heads[labels.index("eye.R")]) / 2
    vertices = rest_body.vertices
    top = vertices[:, 1].max()
    forehead_y, nape_y = eyes[1] + 0.045, head[1] - nape_drop
    front_z, back_z = eyes[2], head[2] - 0.09
    low = np.array([head[0] - 0.14, nape_y - 0.03, head[2] - 0.16])
    high = np.array([head[0] + 0.14, top + thickness + 0.02, head[2] + 0.16])
    shape = np.ceil((high - low) / GRID_M).astype(int) + 1
    axes = [low[k] + GRID_M * np.arange(shape[k]) for k in range(3)]
    z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")  # x fastest, as igl wants
    grid = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    blend = np.clip((grid[:, 2] - back_z) / (front_z - back_z), 0, 1)
    hairline = nape_y + (forehead_y - nape_y) * blend
    field = np.maximum(signed_distance(vertices, rest_body.faces, grid) - thickness, hairline - grid[:, 1])
    out_v, out_f = igl.marching_cubes(field, grid, int(shape[0]), int(shape[1]), int(shape[2]), 0.0)[:2]
    out_v, out_f = np.asarray(out_v, np.float64), np.asarray(out_f, np.int64)
    a, b, c = out_v[out_f[:, 0]], out_v[out_f[:, 1]], out_v[out_f[:, 2]]
    if np.einsum("ij,ij->i", a - out_v.mean(0), np.cross(b - a, c - a)).sum() < 0:
        out_f = out_f[:, ::-1]
    return out_v, out_f


def pose_hair(vertices, rest_body, target_body):
    """The hair moved with the head from the rest pose to ``target_body``'s pose."""
    index = rest_body.bone_labels.index("head")
    transform = target_body.bone_transforms[index] @ np.linalg.inv(rest_body.bone_transforms[index])
    return vertices @ transform[:3, :3].T + transform[:3, 3]
