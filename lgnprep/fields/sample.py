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

import time

import numpy as np

from lgnprep import conventions
from lgnprep.config import SampleFieldsConfig
from lgnprep.errors import LgnprepError
from lgnprep.geometry.garment import GarmentField
from lgnprep.geometry.gif import gif
from lgnprep.geometry.sampling import area_sample, boundary_sample
from lgnprep.geometry.sdf import signed_distance
from lgnprep.geometry.winding import inside_out
from lgnprep.outfits.folder import load_outfit

#: The sample-fields section of the config (``lgnprep.config.SampleFieldsConfig``).
#: Datasets of one outfit in a field shard (``docs/shards.md``).
DATASETS = ("sdf/points", "sdf/values", "sdf/gif", "sdf/source_layer", "sdf/beside", "surface/points", "surface/normals",
            "surface/layer", "gif/points", "gif/values", "gif/source_layer")
#: Fast winding numbers (libigl's accuracy scale 2) are within ~4e-3 of exact (DESIGN.md):
#: within this margin of a GIF threshold they are evaluated again at accuracy scale 4...
EXACT_MARGIN = 0.02
#: ...which is within ~1.5e-4 of exact (measured, tests/geometry/test_winding.py): within this
#: margin of a threshold they are evaluated a third time at accuracy scale 8...
FINE_MARGIN = 1e-3
#: libigl's accuracy scale of the second pass.
FINE_ACCURACY = 4.0
#: ...which is within ~3.3e-5 of exact (measured: tests/geometry/test_winding.py holds it below a
#: fifth of this; below 7e-6 on the GIF samples of 1-cm garments): within this margin of a
#: threshold the exact sum decides.
FINEST_MARGIN = 2e-4
#: libigl's accuracy scale of the third pass (5 us a point on a 1-cm garment; exact: 35-110 us).
FINEST_ACCURACY = 8.0


def _near_thresholds(w, field, margin):
    root = np.sqrt(field.w_h ** 2 + 4 * field.delta)
    near = np.zeros(len(w), dtype=bool)
    for threshold in ((field.w_h + root) / 2, (field.w_h - root) / 2):  # h'(W) = delta
        near |= np.abs(w - threshold) < margin
    return near


def gif_values(field, points):
    """GIF at ``points``: fast winding numbers, refined near the two thresholds.

    The GIF samples crowd around its 0.5 level set, where a fast-winding error of a few 1e-3
    flips the value (measured: 2.8% of the GIF samples of a tube). Points whose fast W lies
    within ``EXACT_MARGIN`` of a threshold are evaluated again at the finer accuracy scale 4,
    those of them within ``FINE_MARGIN`` at scale 8, and those within ``FINEST_MARGIN``
    exactly: each margin is at least 5x the largest error measured for its evaluation, as the
    single margin was before (same values, about a hundredth of the exact sums).
    """
    w = field.winding(points)
    if field.exact:
        return gif(w, field.w_h, field.delta)
    near = np.arange(len(points))
    passes = ((EXACT_MARGIN, {"accuracy": FINE_ACCURACY}), (FINE_MARGIN, {"accuracy": FINEST_ACCURACY}),
              (FINEST_MARGIN, {"exact": True}))
    for margin, evaluation in passes:
        near = near[_near_thresholds(w[near], field, margin)]
        if len(near) == 0:
            break
        w[near] = field.winding(points[near], **evaluation)
    return gif(w, field.w_h, field.delta)


def check_orientation(folder, meta, layers):
    """Refuse a garment layer that is inside out (winding number about -1 around the body):
    its remesh, SDF and GIF would all be wrong."""
    body = layers[0].vertices[:: max(1, len(layers[0].vertices) // 4000)]
    for k, layer in enumerate(layers[1:], start=1):
        if inside_out(layer.vertices, layer.faces, body):
            raise LgnprepError(f"{folder}/{meta['layers'][k]['mesh']}: layer {k} ({layer.category}) is inside out: "
                               "its winding number is about -1 around the body (its faces point inwards); flip its "
                               "faces, or import the garment again (lgnprep garments import turns it round)")


def beside_flags(covers, layers, zero_sets, points, values, gif):
    """``sdf/beside``: (P, L) uint8. For each covering pair ``[j, i]``, the samples the covering
    check counts against it (within 1 mm of layer ``i``, in both GIFs, within 5 cm of ``j`` and
    outside it: ``s_j >= s_i``) are marked 1 in ``j``'s column where the nearest vertex of ``i``
    lies outside ``j`` (its SDF to ``j``'s watertight remesh > 0) on a patch that never passes
    through ``j``'s cloth (:func:`lgnprep.geometry.contact.beside_vertices`): an arm beside a
    sleeveless coat, in the coat's GIF region, is beside it, not under it, and the check does not
    count it (:func:`lgnprep.fields.inspect.covering_check`). 0 everywhere else, and in the body's
    column. Only pairs with such samples cost a look at the meshes (most have none)."""
    from scipy.spatial import cKDTree

    from lgnprep.geometry.contact import Surface, beside_vertices

    flags = np.zeros(values.shape, dtype=np.uint8)
    n = len(layers)
    for j, i in covers:
        j, i = int(j), int(i)
        if not (0 < j < n and 0 <= i < n and i != j):
            continue
        counted = ((gif[:, j] == 1) & (gif[:, i] == 1) & (np.abs(values[:, i]) < conventions.COVER_NEAR_INNER)
                   & (values[:, j] < conventions.COVER_NEAR) & (values[:, j] >= values[:, i]))
        rows = np.flatnonzero(counted)
        if not len(rows):
            continue
        outside = signed_distance(*zero_sets[j], layers[i].vertices) > 0
        inner = Surface(layers[i].vertices, layers[i].faces, closed=i == 0)
        beside = beside_vertices(inner, Surface(layers[j].vertices, layers[j].faces, closed=False), outside)
        if beside.any():
            _, vertex = cKDTree(layers[i].vertices).query(points[rows])
            flags[rows[beside[vertex]], j] = 1
    return flags


def sample_outfit(folder, config=SampleFieldsConfig(), seed=0, timings=None):
    """All samples of one outfit as a dict of arrays (see ``docs/shards.md``)."""
    meta, layers = load_outfit(folder)
    check_orientation(folder, meta, layers)
    return sample_layers(meta, layers, config, seed, timings)


def sample_layers(meta, layers, config=SampleFieldsConfig(), seed=0, timings=None):
    """:func:`sample_outfit` of an outfit in memory: its ``meta`` (the outfit.json) and
    ``layers`` (:class:`~lgnprep.outfits.folder.Layer`, the body first)."""
    clock = time.perf_counter
    timings = {} if timings is None else timings

    def tick(key, start):
        timings[key] = timings.get(key, 0.0) + clock() - start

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
        level_v, level_f = fields[index].gif_level_set(config.gif_padding, config.gif_resolution)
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
    start = clock()
    sdf_beside = beside_flags(meta.get("covers") or [], layers, zero_sets, sdf_points, sdf_values, sdf_gif)
    tick("beside", start)

    result = {
        "meta": meta,
        "layer_names": [l.name for l in layers],
        "layer_categories": [l.category for l in layers],
        "sdf/points": sdf_points.astype(np.float32),
        "sdf/values": sdf_values.astype(np.float32),
        "sdf/gif": sdf_gif,
        "sdf/source_layer": np.concatenate(sdf_source),
        "sdf/beside": sdf_beside,
        "surface/points": np.concatenate(surface_points).astype(np.float32),
        "surface/normals": np.concatenate(surface_normals).astype(np.float32),
        "surface/layer": np.concatenate(surface_layer),
        "gif/points": gif_points.astype(np.float32),
        "gif/values": gif_values_,
        "gif/source_layer": np.concatenate(gif_source) if gif_source else np.zeros(0, np.int8),
    }
    # Rows in a seeded random order (drawn after every sample, which stays the same): any
    # contiguous run of rows is then a uniform random subset, which the training loader reads
    # as one slice instead of a scattered selection (docs/shards.md).
    for group in ("sdf", "surface", "gif"):
        names = [name for name in DATASETS if name.startswith(group + "/")]
        order = rng.permutation(len(result[names[0]]))
        for name in names:
            result[name] = result[name][order]
    return result
