"""Ground-truth SDF and GIF samples of one outfit (SPEC.md, "Sampling one outfit for training").

Per layer ``l`` (0 = body):

* ``surface_count`` points area-uniform on the layer's SDF zero level set (the body mesh; for
  a garment, its watertight remesh ``W = 0.5``), kept unperturbed with their normals
  (``surface/``), and perturbed by ``N(0, sigma)`` as near-surface SDF samples;
* uniform random points in the outfit's bounds, ``surface_count / uniform_ratio`` per layer;

every SDF sample gets the SDF of every layer (and the GIF of every layer, for the covering
loss). Per garment layer, GIF samples: points on the 0.5 level set of its GIF (marching cubes of
``h'(W) - delta`` on a grid, area-uniform on that surface) perturbed by ``N(0, sigma)``,
uniform points at 1:``uniform_ratio``, and points along the garment's boundary edges perturbed
by ``N(0, boundary_sigma)``; every GIF sample gets the GIF of every layer (body: 1).
"""

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from lgnprep.conventions import GIF_DELTA, W_H
from lgnprep.errors import LgnprepError


@dataclass(frozen=True)
class SampleConfig:
    """Counts and scales of the samples; the paper's values are the defaults."""

    surface_count: int = 20480  # per layer, on the surface
    sigma: float = 0.05  # m, perturbation of surface and GIF level-set points
    uniform_ratio: int = 16  # near-surface : uniform
    gif_count: int = 20480  # per garment layer, on the GIF 0.5 level set
    boundary_count: int = 2048  # per garment layer, along its boundary edges
    boundary_sigma: float = 0.01  # m
    bounds_padding: float = 0.1  # m around the outfit's box for uniform samples
    remesh_resolution: int = 256  # watertight remesh grid
    gif_resolution: int = 96  # grid for the GIF level set
    gif_padding: float = 0.25  # m around a garment for its GIF level set (the GIF reaches 15-20 cm out)
    w_h: float = W_H
    delta: float = GIF_DELTA

    def as_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, data):
        known = set(cls.__dataclass_fields__)
        unknown = set(data) - known
        if unknown:
            raise LgnprepError(f"sample config: unknown keys {', '.join(sorted(unknown))}")
        return cls(**data)


def area_sample(vertices, faces, count, rng):
    """``count`` area-uniform points on a triangle mesh and the unit normals of their faces."""
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(cross, axis=1)
    if area.sum() <= 0:
        raise LgnprepError("cannot sample a surface of zero area")
    face = np.searchsorted(np.cumsum(area) / area.sum(), rng.random(count), side="right")
    face = np.minimum(face, len(faces) - 1)
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[face]
    points = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    normals = cross[face] / area[face, None]
    return points, normals


def boundary_sample(vertices, faces, count, rng):
    """``count`` points uniform by length along a mesh's boundary edges."""
    from lgnprep.geometry.topology import edge_incidence

    edges, incidence, _ = edge_incidence(faces)
    boundary = edges[incidence == 1]
    if len(boundary) == 0:
        return np.zeros((0, 3))
    a, b = vertices[boundary[:, 0]], vertices[boundary[:, 1]]
    length = np.linalg.norm(b - a, axis=1)
    edge = np.minimum(np.searchsorted(np.cumsum(length) / length.sum(), rng.random(count), side="right"),
                      len(boundary) - 1)
    t = rng.random(count)[:, None]
    return a[edge] + t * (b[edge] - a[edge])


def gif_level_set(field, bounds, resolution, delta):
    """The GIF's 0.5 level set (``h'(W) = delta``) as a triangle mesh, by marching cubes."""
    import igl

    from lgnprep.geometry.gif import open_region

    low, high = bounds
    step = (high - low).max() / (resolution - 1)
    shape = np.maximum(np.ceil((high - low) / step).astype(int) + 1, 2)
    axes = [low[k] + step * np.arange(shape[k]) for k in range(3)]
    z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")  # x varies fastest, as igl wants
    grid = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    values = open_region(field.winding(grid), field.w_h) - delta
    vertices, faces = igl.marching_cubes(values, grid, int(shape[0]), int(shape[1]), int(shape[2]), 0.0)[:2]
    return np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)


#: Fast winding numbers are within ~4e-3 of exact (DESIGN.md); within this margin of a GIF
#: threshold the exact winding number decides.
EXACT_MARGIN = 0.02


def gif_values(field, points):
    """GIF at ``points``: fast winding numbers, exact ones near the two thresholds.

    The GIF samples crowd around its 0.5 level set, where a fast-winding error of a few 1e-3
    flips the value (measured: 2.8% of the GIF samples of a tube); points whose fast W lies
    within ``EXACT_MARGIN`` of a threshold are recomputed exactly.
    """
    from lgnprep.geometry.gif import gif
    from lgnprep.geometry.winding import winding_number

    w = field.winding(points)
    root = np.sqrt(field.w_h ** 2 + 4 * field.delta)
    thresholds = ((field.w_h + root) / 2, (field.w_h - root) / 2)  # h'(W) = delta
    near = np.zeros(len(points), dtype=bool)
    for threshold in thresholds:
        near |= np.abs(w - threshold) < EXACT_MARGIN
    if near.any():
        w[near] = winding_number(field.vertices, field.faces, points[near], exact=True)
    return gif(w, field.w_h, field.delta)


@dataclass
class Layer:
    name: str
    category: str
    vertices: np.ndarray
    faces: np.ndarray


def load_outfit(folder):
    """``(meta, [Layer, ...])`` of an outfit folder written by ``lgnprep combine``."""
    import trimesh

    folder = Path(folder)
    meta_path = folder / "outfit.json"
    if not meta_path.exists():
        raise LgnprepError(f"{meta_path}: missing (not an outfit folder written by lgnprep combine)")
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as error:
        raise LgnprepError(f"{meta_path}: not valid JSON ({error})")
    for key in ("id", "layers", "covers", "pose"):
        if key not in meta:
            raise LgnprepError(f"{meta_path}: missing metadata {key!r}")
    layers = []
    for entry in meta["layers"]:
        path = folder / entry["mesh"]
        if not path.exists():
            raise LgnprepError(f"{path}: missing (listed in {meta_path})")
        mesh = trimesh.load(path, process=False, force="mesh")
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        if len(mesh.faces) == 0:
            raise LgnprepError(f"{path}: empty mesh")
        if not np.isfinite(vertices).all():
            raise LgnprepError(f"{path}: NaN or infinite vertex coordinates")
        layers.append(Layer(entry.get("name", entry["category"]), entry["category"], vertices,
                            np.asarray(mesh.faces, dtype=np.int64)))
    if layers[0].category != "body":
        raise LgnprepError(f"{meta_path}: layer 0 must be the body")
    return meta, layers


def sample_outfit(folder, config=SampleConfig(), seed=0, timings=None):
    """All samples of one outfit as a dict of arrays (see ``docs/shards.md``)."""
    import time

    from lgnprep.geometry.garment import GarmentField
    from lgnprep.geometry.sdf import signed_distance

    clock = time.perf_counter
    timings = {} if timings is None else timings

    def tick(key, start):
        timings[key] = timings.get(key, 0.0) + clock() - start

    meta, layers = load_outfit(folder)
    rng = np.random.default_rng(seed)
    n_layers = len(layers)
    start = clock()
    fields = [None] + [GarmentField(l.vertices, l.faces, resolution=config.remesh_resolution,
                                    w_h=config.w_h, delta=config.delta) for l in layers[1:]]
    zero_sets = [(layers[0].vertices, layers[0].faces)] + [f.watertight_mesh for f in fields[1:]]
    tick("watertight", start)

    everything = np.concatenate([l.vertices for l in layers])
    low, high = everything.min(axis=0) - config.bounds_padding, everything.max(axis=0) + config.bounds_padding
    n_uniform = config.surface_count // config.uniform_ratio

    start = clock()
    surface_points, surface_normals, surface_layer, sdf_points, sdf_source = [], [], [], [], []
    for index, (v, f) in enumerate(zero_sets):
        points, normals = area_sample(v, f, config.surface_count, rng)
        surface_points.append(points)
        surface_normals.append(normals)
        surface_layer.append(np.full(len(points), index, dtype=np.int8))
        sdf_points.append(points + rng.normal(0.0, config.sigma, points.shape))
        sdf_source.append(np.full(len(points), index, dtype=np.int8))
        sdf_points.append(low + (high - low) * rng.random((n_uniform, 3)))
        sdf_source.append(np.full(n_uniform, -1, dtype=np.int8))
    sdf_points = np.concatenate(sdf_points)
    gif_points, gif_source = [], []
    for index in range(1, n_layers):
        garment = layers[index]
        g_low = garment.vertices.min(axis=0) - config.gif_padding
        g_high = garment.vertices.max(axis=0) + config.gif_padding
        level_v, level_f = gif_level_set(fields[index], (g_low, g_high), config.gif_resolution, config.delta)
        if len(level_f):
            points, _ = area_sample(level_v, level_f, config.gif_count, rng)
            gif_points.append(points + rng.normal(0.0, config.sigma, points.shape))
            gif_source.append(np.full(len(points), index, dtype=np.int8))
        n_gif_uniform = config.gif_count // config.uniform_ratio
        gif_points.append(low + (high - low) * rng.random((n_gif_uniform, 3)))
        gif_source.append(np.full(n_gif_uniform, -1, dtype=np.int8))
        edge_points = boundary_sample(garment.vertices, garment.faces, config.boundary_count, rng)
        gif_points.append(edge_points + rng.normal(0.0, config.boundary_sigma, edge_points.shape))
        gif_source.append(np.full(len(edge_points), index, dtype=np.int8))
    gif_points = np.concatenate(gif_points) if gif_points else np.zeros((0, 3))
    tick("sampling", start)

    start = clock()
    sdf_values = np.empty((len(sdf_points), n_layers), dtype=np.float64)
    for index, (v, f) in enumerate(zero_sets):
        sdf_values[:, index] = signed_distance(v, f, sdf_points)
    tick("sdf", start)
    start = clock()
    sdf_gif = np.ones((len(sdf_points), n_layers), dtype=np.uint8)
    gif_values_ = np.ones((len(gif_points), n_layers), dtype=np.uint8)
    for index in range(1, n_layers):
        sdf_gif[:, index] = gif_values(fields[index], sdf_points)
        gif_values_[:, index] = gif_values(fields[index], gif_points)
    tick("gif", start)

    return {
        "meta": meta,
        "layer_names": [l.name for l in layers],
        "layer_categories": [l.category for l in layers],
        "sdf/points": sdf_points.astype(np.float32),
        "sdf/values": sdf_values.astype(np.float32),
        "sdf/gif": sdf_gif,
        "sdf/source_layer": np.concatenate(sdf_source),
        "surface/points": np.concatenate(surface_points).astype(np.float32),
        "surface/normals": np.concatenate(surface_normals).astype(np.float32),
        "surface/layer": np.concatenate(surface_layer),
        "gif/points": gif_points.astype(np.float32),
        "gif/values": gif_values_,
        "gif/source_layer": np.concatenate(gif_source) if gif_source else np.zeros(0, np.int8),
    }
