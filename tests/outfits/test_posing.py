"""Posing that keeps cloth cloth: no garment folds through itself after posing or after the
correction (vcglib's exact triangle-triangle test), and the shape stays close to the skinned one."""

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.ndimage

from lgnprep.geometry.triangles import self_intersecting_faces
from lgnprep.geometry.untangle import untangle
from tests.reference import realdata_dir

#: Documented bounds (docs/outfits.md) on the shape change from the plain skinned copy.
MAX_DISPLACEMENT_M = 0.08
MEAN_DISPLACEMENT_M = 0.005


@pytest.fixture(scope="module")
def posed(synthesized, making_body):
    """Every synthesized variant skinned into every pose, before and after untangling."""
    from lgnprep.body import pose_names
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.skinning import pose_garment, transfer_weights

    results = {}
    targets = {pose: make_body(pose=pose) for pose in pose_names()}
    for key, (_, vertices, faces) in synthesized.items():
        bones, weights = transfer_weights(vertices, faces, making_body)
        for pose, target in targets.items():
            skinned = pose_garment(vertices, bones, weights, making_body, target)
            results[key + (pose,)] = (skinned, untangle(skinned, faces), faces)
    return results


def test_every_variant_in_every_pose_comes_out_without_self_intersection(posed):
    skinned_faces = 0
    for key, (skinned, result, faces) in posed.items():
        skinned_faces += result.faces_before
        assert result.faces_after == 0, key
        assert self_intersecting_faces(result.vertices, faces) == 0, key  # checked afresh
    assert len(posed) == 12 * 7 and skinned_faces > 0  # skinning alone does fold some


def test_untangling_keeps_the_shape(posed):
    for key, (skinned, result, faces) in posed.items():
        moved = np.linalg.norm(result.vertices - skinned, axis=1)
        assert moved.max() <= MAX_DISPLACEMENT_M and moved.mean() <= MEAN_DISPLACEMENT_M, (key, moved.max())
        if result.faces_before == 0:
            assert np.array_equal(result.vertices, skinned), key  # nothing to do: bit for bit


def test_untangle_removes_a_fold_and_leaves_the_rest_alone():
    """A strip whose end is turned back over itself (170 degrees) and dipped so that it pierces
    the strip: relaxed locally until no face crosses another; the far end is untouched."""
    from lgnprep.geometry.triangles import self_intersection_mask

    columns, rows = 60, 15
    x, y = np.meshgrid(np.linspace(0, 2, columns), np.linspace(0, 0.5, rows))
    vertices = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    quads = np.array([[i * columns + j, i * columns + j + 1, (i + 1) * columns + j + 1, (i + 1) * columns + j]
                      for i in range(rows - 1) for j in range(columns - 1)])
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    folded = vertices.copy()
    beyond = vertices[:, 0] - 1.6
    flap = beyond > 0
    angle = np.radians(10.0)
    folded[flap, 0] = 1.6 - beyond[flap] * np.cos(angle)
    folded[flap, 2] = beyond[flap] * np.sin(angle) - 0.05
    assert self_intersection_mask(folded, faces).sum() > 20
    result = untangle(folded, faces)
    assert result.faces_after == 0 and self_intersecting_faces(result.vertices, faces) == 0
    far = vertices[:, 0] < 0.5
    assert np.array_equal(result.vertices[far], folded[far])


def test_untangling_a_push_against_its_start_keeps_the_cloth_round():
    """A coarse tube (5 cm radius, faces 2.6 x 3 cm: an arm's sleeve at the demo's 3 cm cloth) with
    one vertex slid two sections round, folding its faces over their neighbours. Smoothing the
    positions unfolds it by flattening the tube (its radius off by about 3 cm); smoothing the move
    against the tube it came from (``reference``) unfolds it and keeps the tube within 1 mm."""
    from lgnprep.geometry.shapes import open_tube
    from lgnprep.geometry.triangles import self_intersection_mask

    tube, faces = open_tube(0.05, 0.3, 12, 11)
    moved = tube.copy()
    k = 5 * 12 + 3
    moved[k] += 2.0 * (tube[k + 1] - tube[k])
    assert self_intersection_mask(moved, faces).sum() > 0
    off = {}
    for name, reference in (("positions", None), ("move", tube)):
        result = untangle(moved, faces, reference=reference)
        assert result.faces_after == 0 and self_intersecting_faces(result.vertices, faces) == 0
        off[name] = np.abs(np.linalg.norm(result.vertices[:, [0, 2]], axis=1) - 0.05).max()
    assert off["move"] < 1e-3 < 0.01 < off["positions"]


@pytest.fixture(scope="module")
def makehuman_outfits(tmp_path_factory, anny_available):
    from lgnprep.garments.build import import_makehuman
    from lgnprep.outfits.combine import combine

    root = tmp_path_factory.mktemp("makehuman")
    import_makehuman([realdata_dir() / "makehuman"], root / "lib", log=lambda m: None)
    rules = root / "suit.yaml"
    rules.write_text("combinations:\n  - name: suit\n    layers: [shirt, pant]\n")
    records = combine(root / "lib", root / "outfits", poses=["rest", "walk"], count=2, seed=1,
                      rules_path=rules, log=lambda m: None)
    return root / "outfits", records


def test_a_combined_makehuman_outfit_has_no_self_intersection_after_correction(makehuman_outfits):
    import trimesh

    out, records = makehuman_outfits
    written = [r for r in records if r["status"] == "ok"]
    assert written
    assert not any("folds through itself" in (r["reason"] or "") for r in records)
    folded_by_the_push = sum(c["folded_by_correction"] for r in records for c in r["correction"][1:])
    assert folded_by_the_push > 0  # the suits start inside the body: the correction's push folds them...
    for record in written:  # ...and the written layers are clean, by the exact test on the files
        meta = json.loads((out / record["id"] / "outfit.json").read_text())
        for layer in meta["layers"][1:]:
            mesh = trimesh.load(out / record["id"] / layer["mesh"], process=False)
            assert self_intersecting_faces(np.asarray(mesh.vertices), np.asarray(mesh.faces)) == 0


def test_complete_masks_contain_their_layer_in_all_views(tmp_path, anny_available):
    """A short-sleeve shirt over a pant on anny: every surface sample of every layer projects
    into the layer's complete mask (one pixel allowed) in all 8 views."""
    pytest.importorskip("pyrender")
    from lgnprep.garments.build import synth_library
    from lgnprep.geometry.sampling import area_sample
    from lgnprep.outfits.combine import combine
    from lgnprep.outfits.folder import load_outfit
    from lgnprep.config import RenderViewsConfig
    from lgnprep.render.views import render_outfit

    library = tmp_path / "lib"
    synth_library(library, seed=3, count=1, spacing=0.02, log=lambda m: None, cloth=False)
    for folder in library.iterdir():
        if folder.is_dir() and folder.name not in ("shirt_short_00", "pant_long_00"):
            import shutil

            shutil.rmtree(folder)
    rules = tmp_path / "rules.yaml"
    rules.write_text("combinations:\n  - name: s\n    layers: [pant, shirt]\n")
    (record,) = combine(library, tmp_path / "outfits", poses=["rest"], count=1, rules_path=rules,
                        log=lambda m: None)
    assert record["status"] == "ok"
    folder = Path(tmp_path / "outfits" / record["id"])
    size = 128
    views = render_outfit(folder, RenderViewsConfig(views=8, size=size), seed=0)
    _, layers = load_outfit(folder)
    for k, layer in enumerate(layers):
        points, _ = area_sample(layer.vertices, layer.faces, 20000, np.random.default_rng(k))
        for v in range(8):
            projected = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ views["calib"][v].astype(float).T
            col = np.floor((projected[:, 0] + 1) * size / 2).astype(int)
            row = np.floor((projected[:, 1] + 1) * size / 2).astype(int)
            grown = scipy.ndimage.binary_dilation(views["mask_complete"][v, k], np.ones((3, 3), bool))
            assert grown[row, col].all(), (layer.category, v, 1 - grown[row, col].mean())
