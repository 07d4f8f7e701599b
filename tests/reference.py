"""Independent references for the tests: brute-force formulas that share no code with lgnprep."""

import os
from pathlib import Path

import numpy as np


def brute_force_winding(vertices, faces, points):
    """Exact winding number by the Van Oosterom-Strackee solid angle of every triangle.

    ``(N,) float64``; O(N F) memory in blocks, for small meshes only.
    """
    tri = vertices[faces]  # (F, 3, 3)
    out = np.empty(len(points))
    for start in range(0, len(points), 256):
        p = points[start : start + 256]
        a, b, c = (tri[None, :, k, :] - p[:, None, :] for k in range(3))  # (n, F, 3)
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        numerator = np.einsum("nfi,nfi->nf", a, np.cross(b, c))
        denominator = (
            la * lb * lc
            + np.einsum("nfi,nfi->nf", a, b) * lc
            + np.einsum("nfi,nfi->nf", a, c) * lb
            + np.einsum("nfi,nfi->nf", b, c) * la
        )
        out[start : start + 256] = (2 * np.arctan2(numerator, denominator)).sum(axis=1) / (4 * np.pi)
    return out


def assert_close(actual, expected, atol, what="values"):
    """Assert ``|actual - expected| <= atol`` and report the worst element and where."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    error = np.abs(actual - expected)
    worst = int(np.argmax(error)) if error.size else 0
    assert error.size == 0 or error.max() <= atol, (
        f"{what}: max abs difference {error.max():.3e} > {atol:.1e} at index {worst} "
        f"(actual {actual.ravel()[worst]!r}, expected {expected.ravel()[worst]!r})"
    )


def realdata_dir():
    """``../shared/realdata`` beside the repository (or ``$LGNPREP_REALDATA``), else skip."""
    env = os.environ.get("LGNPREP_REALDATA")
    path = Path(env) if env else Path(__file__).resolve().parents[2] / "shared" / "realdata"
    if not (path / "MANIFEST.tsv").exists():
        import pytest  # here: the benchmarks import this module without pytest installed

        pytest.skip(f"real meshes not available at {path} (set LGNPREP_REALDATA)")
    return path



def write_outfit(folder, outfit_id, layers, covers=None):
    """An outfit folder as ``lgnprep combine`` writes it, from ``[(category, vertices, faces)]``
    (layer 0 = the body): analytic outfits for the stages that read outfits."""
    import json

    from lgnprep.io.mesh import write_ply

    folder = Path(folder) / outfit_id
    folder.mkdir(parents=True)
    entries = []
    for k, (category, vertices, faces) in enumerate(layers):
        mesh = f"layer_{k:02d}_{category}.ply"
        write_ply(folder / mesh, vertices, faces)
        entries.append({"index": k, "category": category, "name": f"{category}_{k}", "mesh": mesh})
    if covers is None:
        covers = [[j, i] for j in range(1, len(layers)) for i in range(j)]
    (folder / "outfit.json").write_text(json.dumps(
        {"id": outfit_id, "layers": entries, "covers": covers, "pose": "rest"}))
    return folder


def sleeve_outfit_layers():
    """An analytic 3-layer outfit: a sphere body (r 12 cm) in an open tube "shirt" (r 15 cm, 50 cm
    long) under a shorter, wider open tube "coat" (r 19 cm, 30 cm, 5 cm lower)."""
    from lgnprep.geometry.shapes import open_tube, sphere

    shirt_v, shirt_f = open_tube(0.15, 0.5, 64, 24)
    coat_v, coat_f = open_tube(0.19, 0.3, 64, 16)
    return [("body", *sphere(0.12, 4)), ("shirt", shirt_v, shirt_f), ("coat", coat_v + [0.0, -0.05, 0.0], coat_f)]


def sleeve_shards(root, fields_config, views_config):
    """The sleeve outfit (:func:`sleeve_outfit_layers`) written under ``root/outfits`` and its
    field and view shards under ``root/shards`` (configs as given); returns ``root/shards``."""
    from lgnprep.fields.stage import sample_fields
    from lgnprep.render.stage import render_views

    write_outfit(root / "outfits", "o0000_rest", sleeve_outfit_layers())
    sample_fields(root / "outfits", root / "shards", config=fields_config, log=lambda m: None)
    render_views(root / "outfits", root / "shards", config=views_config, log=lambda m: None)
    return root / "shards"
