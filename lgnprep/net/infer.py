"""``lgn infer``: layered meshes from one image (SPEC.md, "Inference").

Marching cubes of each layer's predicted SDF on a grid in the camera's box; where both GIFs are
1 and ``i`` is covered by ``j``, ``s_j = s_i - ε`` wherever ``s_j > s_i - ε``; each garment mesh
is then trimmed by its GIF on the vertices (triangles whose vertices disagree are cut along the
linear zero crossing of ``GIF - 0.5``).
"""

import json
from pathlib import Path

import numpy as np
import torch

from lgnprep.categories import LABELS, NET_SLOTS as SLOTS
from lgnprep.config import ModelConfig
from lgnprep.errors import LgnprepError
from lgnprep.io.atomic import write_text
from lgnprep.io.mesh import write_ply
from lgnprep.names import PREDICTION
from lgnprep.net.data import PGN_COLOURS
from lgnprep.net.model import LayeredGarmentNet
from lgnprep.net.train import load_checkpoint, load_weights

EPSILON = 1e-3


def postprocess(s, h, covers, epsilon=EPSILON, grid_shape=None):
    """Enforce the covering relationship on predicted SDFs: ``s (N, K)``, ``h (N, K)`` in [0, 1].

    ``covers``: ``(j, i)`` column pairs, applied in the covering relation's topological order
    (:func:`covering_order`: a layer only after every layer it covers is final) so chains hold. With
    ``grid_shape`` (the points are a grid), the overlap is dilated by two grid cells, so that the
    marching-cubes cells straddling a GIF boundary are constrained at all their corners (measured:
    without it the trimmed coat and shirt of a test outfit crossed in those cells). Returns a copy.
    """
    s = np.array(s, dtype=np.float64, copy=True)
    for j, i in covering_order(covers):
        both = (h[:, j] > 0.5) & (h[:, i] > 0.5)
        if grid_shape is not None:
            import scipy.ndimage

            both = scipy.ndimage.binary_dilation(both.reshape(grid_shape), np.ones((3, 3, 3), bool),
                                                 iterations=2).ravel()
        fix = both & (s[:, j] > s[:, i] - epsilon)
        s[fix, j] = s[fix, i] - epsilon
    return s


def covering_order(covers):
    """The ``(j, i)`` pairs ordered so that every pair of an outer layer ``j`` comes after all the
    pairs that change its inner layers: by each outer layer's depth in the covering relation
    (a layer covering nothing has depth 0, ``j`` one more than the deepest layer it covers).
    Layer indices alone do not give that order: listed as pant, shirt, coat with the pant over
    the shirt, the pant (1) would be fixed against the shirt (2) before the shirt was fixed
    against the body. A cycle is an error."""
    pairs = sorted({(int(j), int(i)) for j, i in covers})
    inner = {}
    for j, i in pairs:
        inner.setdefault(j, set()).add(i)
    depth, visiting = {}, set()

    def depth_of(layer):
        if layer in depth:
            return depth[layer]
        if layer in visiting:
            raise LgnprepError(f"covering pairs {pairs}: layer {layer} covers itself through a cycle")
        visiting.add(layer)
        depth[layer] = 1 + max((depth_of(i) for i in inner.get(layer, ())), default=-1)
        visiting.discard(layer)
        return depth[layer]

    return sorted(pairs, key=lambda pair: (depth_of(pair[0]), pair))


def trim(vertices, faces, g):
    """Keep the part of a triangle mesh where the per-vertex field ``g > 0``.

    Triangles with all three ``g > 0`` stay; those whose vertices disagree are cut along the
    linear zero crossing of ``g`` on their edges (one or two triangles kept). Returns
    ``(vertices, faces)``; cut points on a shared edge are shared.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    g = np.asarray(g, dtype=np.float64)
    inside = g > 0
    new_vertices = [vertices]
    cut_index = {}

    def cut(a, b):
        key = (min(a, b), max(a, b))
        if key not in cut_index:
            t = g[a] / (g[a] - g[b])
            cut_index[key] = len(vertices) + len(cut_index)
            new_vertices.append((vertices[a] + t * (vertices[b] - vertices[a]))[None])
        return cut_index[key]

    kept = [faces[inside[faces].all(axis=1)]]
    extra = []
    for face in faces[inside[faces].any(axis=1) & ~inside[faces].all(axis=1)]:
        flags = inside[face]
        # rotate so the lone vertex (the one differing from the other two) comes first
        lone = int(np.flatnonzero(flags != (flags.sum() >= 2))[0])
        a, b, c = face[lone], face[(lone + 1) % 3], face[(lone + 2) % 3]
        ab, ac = cut(a, b), cut(a, c)
        if inside[a]:  # one vertex inside: a triangle
            extra.append([a, ab, ac])
        else:  # two inside: a quad b, c, ac, ab
            extra += [[ab, b, c], [ab, c, ac]]
    if extra:
        kept.append(np.array(extra, dtype=np.int64))
    all_vertices = np.concatenate(new_vertices)
    all_faces = np.concatenate(kept) if kept else np.zeros((0, 3), np.int64)
    used = np.unique(all_faces)
    remap = np.full(len(all_vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return all_vertices[used], remap[all_faces]


def load_model(checkpoint, device="cpu"):
    """``(model, config dict)`` of a checkpoint, read with ``weights_only=True``; its model
    section is range-checked before the model is built, and its weights must fit the model and
    be finite (:func:`~lgnprep.net.train.load_weights`)."""

    state = load_checkpoint(checkpoint, device)
    sizes = ModelConfig.from_dict(state["config"]["model"], f"{checkpoint}: config section 'model'")
    model = LayeredGarmentNet(sizes).to(device)
    load_weights(model, state["model"], checkpoint)
    model.eval()
    return model, state["config"]


def _grid(calib, resolution):
    """World points of a ``resolution^3`` grid over the camera's box: x, y in [-1, 1], z in [-h, h]."""
    half = 1.0 / np.linalg.norm(calib[0, :3])
    axis = (np.arange(resolution) + 0.5) / resolution * 2 - 1
    z, y, x = np.meshgrid(axis * half, axis, axis, indexing="ij")  # x fastest, as igl wants
    camera = np.stack([x.ravel(), y.ravel(), z.ravel(), np.ones(x.size)], axis=1)
    return (camera @ np.linalg.inv(calib).T)[:, :3]


@torch.no_grad()
def _query(query, features, calib, points, slots, device, chunk=65536):
    """``(points, rows)`` of a query over chunks of the grid."""
    out = []
    n = len(slots)
    for start in range(0, len(points), chunk):
        block = torch.as_tensor(points[start:start + chunk], dtype=torch.float32, device=device)
        out.append(query(features, calib.expand(n, -1, -1), block[None].expand(n, -1, -1), slots).T.cpu().numpy())
    return np.concatenate(out).astype(np.float64)


@torch.no_grad()
def encode_view(model, rgb, segmentation, categories, device="cpu"):
    """The subsystems' features of one view: ``(sdf_features, gif_features)`` per layer / garment."""
    slots = [SLOTS.index(c) for c in categories]
    image = torch.as_tensor(rgb, dtype=torch.float32, device=device).permute(2, 0, 1)[None] / 127.5 - 1.0
    pgn = torch.as_tensor(PGN_COLOURS[segmentation], device=device).permute(2, 0, 1)[None]
    silhouette = torch.as_tensor(segmentation != 0, dtype=torch.float32, device=device)[None, None]
    visible = [silhouette] + [torch.as_tensor(segmentation == LABELS[c], dtype=torch.float32,
                                              device=device)[None, None] for c in categories[1:]]
    visible = torch.cat(visible)  # (L, 1, H, W)
    masks = visible.clone()
    indicator = torch.zeros_like(visible[1:])
    if len(categories) > 1:
        complete, ind = model.masks(pgn.expand(len(slots) - 1, -1, -1, -1), visible[1:], slots[1:])
        masks[1:], indicator = complete.clamp(0, 1), ind.clamp(0, 1)
    front, back = model.normals(image)
    n = len(slots)
    sdf_features = model.encode_sdf(image.expand(n, -1, -1, -1), front.expand(n, -1, -1, -1),
                                    back.expand(n, -1, -1, -1), masks)
    gif_features = model.encode_gif(visible[1:], indicator) if n > 1 else None
    return sdf_features, gif_features


def infer(model, rgb, segmentation, calib, categories, covers, resolution=64, epsilon=EPSILON, device="cpu"):
    """Meshes of every layer from one view.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
    segmentation : (H, W) uint8 labels (lgnprep.categories.LABELS)
    calib : (4, 4) the view's camera (``calib`` of a view shard)
    categories : layer categories inside out, the body first
    covers : ``(j, i)`` layer-index pairs

    Returns ``{layer index: (vertices, faces)}``, and the post-processed grid SDF ``(R^3, L)``.
    """
    import igl

    slots = [SLOTS.index(c) for c in categories]
    sdf_features, gif_features = encode_view(model, rgb, segmentation, categories, device)
    calib_t = torch.as_tensor(calib, dtype=torch.float32, device=device)[None]
    points = _grid(np.asarray(calib, dtype=np.float64), resolution)
    s = _query(model.query_sdf, sdf_features, calib_t, points, slots, device)
    h = np.ones_like(s)
    if len(slots) > 1:
        h[:, 1:] = _query(model.query_gif, gif_features, calib_t, points, slots[1:], device)
    s = postprocess(s, h, covers, epsilon, grid_shape=(resolution,) * 3)
    meshes = {}
    for index in range(len(slots)):
        vertices, faces = igl.marching_cubes(s[:, index], points, resolution, resolution, resolution, 0.0)[:2]
        vertices, faces = np.asarray(vertices), np.asarray(faces, dtype=np.int64)
        if len(faces) and index > 0:
            g = _query(model.query_gif, gif_features[index - 1:index], calib_t, vertices, [slots[index]], device)
            vertices, faces = trim(vertices, faces, g[:, 0] - 0.5)
        meshes[index] = (vertices, faces)
    return meshes, s


def parse_covers(text, categories):
    """``"pant>shirt,coat>shirt"`` -> layer-index pairs; every garment also covers the body."""
    pairs = set()
    for item in filter(None, (text or "").split(",")):
        outer, _, inner = item.partition(">")
        if outer not in categories or inner not in categories:
            raise LgnprepError(f"--covers {text!r}: {item!r} names a layer not in --layers")
        pairs.add((categories.index(outer), categories.index(inner)))
    pairs |= {(j, 0) for j in range(1, len(categories))}
    return sorted(pairs)


def write_meshes(out, meshes, categories, outfit_id=None):
    """``OUT/layer_<k>_<category>.ply`` of every non-empty layer, and ``OUT/prediction.json``
    (``{"outfit": outfit_id, "layers": categories}``: what ``lgn eval`` compares with the ground
    truth; ``outfit_id`` None for an image from elsewhere); returns the paths of the meshes."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for index, (vertices, faces) in meshes.items():
        path = out / f"layer_{index:02d}_{categories[index]}.ply"
        if len(faces):
            write_ply(path, vertices, faces)
            paths.append(path)
    write_text(out / PREDICTION, json.dumps({"outfit": outfit_id, "layers": list(categories)}))
    return paths
