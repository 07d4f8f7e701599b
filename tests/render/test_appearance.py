"""Clothes that look like clothes: wrinkles in the normal maps, seeded fabrics, skin, hair, light."""

import json

import numpy as np
import pytest
import scipy.ndimage

from lgnprep.categories import LABELS

pytest.importorskip("pyrender", reason="the views need pyrender")


def _detail(normals, mask):
    """Variance of the normal map minus its 5-pixel blur, over ``mask``: the fine detail."""
    n = normals.astype(np.float64) / 127.5 - 1
    blurred = scipy.ndimage.uniform_filter(n, size=(5, 5, 1))
    return float(((n - blurred) ** 2).sum(axis=-1)[mask].mean())


def test_wrinkles_show_in_the_normal_maps(tmp_path, making_body, body_distance):
    """A shirt with its seeded wrinkles against the same shirt as a plain offset shell."""
    from lgnprep.garments.build import garment_parameters
    from lgnprep.garments.synth import synthesize
    from lgnprep.config import RenderViewsConfig
    from lgnprep.render.views import render_outfit
    from tests.reference import write_outfit

    params = garment_parameters("shirt", "short", 11, 0, body_distance.spacing)
    plain = dict(params, wrinkle_amplitude=0.0)
    for name, p in (("wrinkled", params), ("plain", plain)):
        v, f = synthesize(making_body, body_distance, p)
        write_outfit(tmp_path / name, "o0000_t_pose", [("body", making_body.vertices, making_body.faces),
                                                       ("shirt", v, f)])
    detail = {}
    for name in ("wrinkled", "plain"):
        views = render_outfit(tmp_path / name / "o0000_t_pose", RenderViewsConfig(views=1, size=256), seed=0)
        mask = scipy.ndimage.binary_erosion(views["mask_visible"][0, 1], iterations=3)
        detail[name] = _detail(views["normal_front"][0], mask)
    assert detail["wrinkled"] > 1.5 * detail["plain"], detail


@pytest.fixture(scope="module")
def combined(tmp_path_factory, anny_available):
    from lgnprep.garments.build import synth_library
    from lgnprep.outfits.combine import combine

    root = tmp_path_factory.mktemp("appearance")
    synth_library(root / "lib", seed=4, count=1, spacing=0.02, log=lambda m: None, cloth=False)
    rules = root / "rules.yaml"
    rules.write_text("combinations:\n  - name: s\n    layers: [pant, shirt]\n")
    records = combine(root / "lib", root / "outfits", poses=["rest"], count=2, seed=3, rules_path=rules,
                      body_params="random", log=lambda m: None)
    return root, [r["id"] for r in records if r["status"] == "ok"]


def test_the_hair_is_labelled_above_the_face_in_a_front_view(combined):
    from lgnprep.config import RenderViewsConfig
    from lgnprep.render.views import render_outfit

    root, ids = combined
    views = render_outfit(root / "outfits" / ids[0], RenderViewsConfig(views=1, size=192), seed=0)
    segmentation = views["segmentation"][0]
    rows = np.arange(segmentation.shape[0])[:, None] * np.ones(segmentation.shape[1])
    hair, face = segmentation == LABELS["hair"], segmentation == LABELS["face"]
    assert hair.sum() > 20 and face.sum() > 20
    assert rows[hair].mean() < rows[face].mean()  # above it: rows grow downwards


def test_appearance_is_recorded_and_the_same_seed_gives_the_same_images(combined, tmp_path):
    from lgnprep.outfits.combine import combine
    from lgnprep.config import RenderViewsConfig
    from lgnprep.render.views import render_outfit

    root, ids = combined
    meta = json.loads((root / "outfits" / ids[0] / "outfit.json").read_text())
    appearance = meta["appearance"]
    assert {"skin_rgb", "hair", "lights"} <= set(appearance) and appearance["lights"]["lights"]
    assert all("fabric" in layer and "uv" in layer for layer in meta["layers"][1:])
    assert meta["body"]["phenotype"] != {k: 0.5 for k in meta["body"]["phenotype"]}  # body_params random
    again = tmp_path / "again"
    rules = root / "rules.yaml"
    combine(root / "lib", again, poses=["rest"], count=2, seed=3, rules_path=rules, body_params="random",
            log=lambda m: None)
    a = render_outfit(root / "outfits" / ids[0], RenderViewsConfig(views=2, size=64), seed=1)
    b = render_outfit(again / ids[0], RenderViewsConfig(views=2, size=64), seed=1)
    assert np.array_equal(a["rgb"], b["rgb"]) and np.array_equal(a["segmentation"], b["segmentation"])
    others = [json.loads((root / "outfits" / i / "outfit.json").read_text())["appearance"] for i in ids[1:]]
    assert all(o["skin_rgb"] != appearance["skin_rgb"] for o in others)  # each combination its own


def test_fabrics_follow_the_seed(tmp_path, anny_available):
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.library import load_garment

    a = synth_library(tmp_path / "a", seed=5, spacing=0.03, log=lambda m: None, cloth=False)
    b = synth_library(tmp_path / "b", seed=5, spacing=0.03, log=lambda m: None, cloth=False)
    c = synth_library(tmp_path / "c", seed=6, spacing=0.03, log=lambda m: None, cloth=False)
    for x, y in zip(a, b):
        assert (x / "fabric.png").read_bytes() == (y / "fabric.png").read_bytes()
        assert (x / "uv.npy").read_bytes() == (y / "uv.npy").read_bytes()
    fabrics = [(load_garment(x).fabric, load_garment(z).fabric) for x, z in zip(a, c)]
    assert sum(f != g for f, g in fabrics) >= len(fabrics) - 1
    kinds = {f["kind"] for f, _ in fabrics} | {g["kind"] for _, g in fabrics}
    assert len(kinds) >= 3


def test_the_hair_lies_on_the_scalp_for_many_bodies_in_every_pose(anny_available):
    """Every hair vertex within its style's bound of the skin: 6 phenotypes (the default and 5
    drawn), each style, all 7 poses (the hair was once built on anny's bind shape and floated
    up to 21 cm off the head)."""
    from lgnprep.appearance.hair import STYLES, hair_bound, hair_mesh, pose_hair
    from lgnprep.body.anny_body import make_body, sample_phenotype
    from lgnprep.body.poses import pose_names
    from lgnprep.geometry import signed_distance

    rng = np.random.default_rng(11)
    for k in range(6):
        phenotype = sample_phenotype(rng) if k else None
        style = list(STYLES)[k % len(STYLES)]
        rest = make_body(phenotype, "rest")
        vertices, faces = hair_mesh(rest, style)
        for pose in pose_names():
            body = rest if pose == "rest" else make_body(phenotype, pose)
            distance = signed_distance(body.vertices, body.faces, pose_hair(vertices, rest, body))
            assert distance.max() <= hair_bound(style), (k, style, pose, distance.max())
            assert np.median(distance) > STYLES[style][0] / 2  # a shell on the scalp, not inside the head


def test_each_outfits_hair_lies_on_its_body(combined):
    import trimesh

    from lgnprep.appearance.hair import hair_bound
    from lgnprep.geometry import signed_distance

    root, ids = combined
    for outfit in ids:
        folder = root / "outfits" / outfit
        style = json.loads((folder / "outfit.json").read_text())["appearance"]["hair"]["style"]
        hair = trimesh.load(folder / "hair.ply", process=False)
        body = trimesh.load(folder / "layer_00_body.ply", process=False)
        distance = signed_distance(np.asarray(body.vertices), np.asarray(body.faces), np.asarray(hair.vertices))
        assert distance.max() <= hair_bound(style), (outfit, distance.max())


def test_cielab_matches_published_values():
    from lgnprep.appearance.colour import delta_e, lab_to_rgb, rgb_to_lab

    assert np.allclose(rgb_to_lab([1.0, 1.0, 1.0]), [100, 0, 0], atol=0.05)
    assert np.allclose(rgb_to_lab([1.0, 0.0, 0.0]), [53.24, 80.09, 67.20], atol=0.1)  # sRGB red, D65
    assert np.allclose(rgb_to_lab([0.0, 0.0, 1.0]), [32.30, 79.19, -107.86], atol=0.1)
    colours = np.random.default_rng(0).uniform(0, 1, (200, 3))
    assert np.allclose(lab_to_rgb(rgb_to_lab(colours)), colours, atol=1e-6)
    assert delta_e([0.5, 0.5, 0.5], [0.5, 0.5, 0.5]) == 0.0


def test_fabric_colours_keep_away_from_the_skin_tone():
    """Seeded fabrics (prints and every other kind) against skin tones along the whole ramp:
    every colour of the fabric as worn is at least MIN_SKIN_DELTA_E from the skin, and no texel
    of its texture within half of it; fabrics that were far already are unchanged."""
    from lgnprep.appearance.colour import MIN_SKIN_DELTA_E, delta_e, skin_tone
    from lgnprep.appearance.fabric import fabric_for_skin, fabric_texture, sample_fabric

    rng = np.random.default_rng(4)
    moved = 0
    for k in range(300):
        fabric, skin = sample_fabric(rng), skin_tone(rng)
        near = delta_e(np.asarray(fabric["colours"]), skin) < MIN_SKIN_DELTA_E
        worn = fabric_for_skin(fabric, skin)
        assert (delta_e(np.asarray(worn["colours"]), skin) >= MIN_SKIN_DELTA_E).all()
        assert worn.get("moved_from_skin", []) == list(np.flatnonzero(near))
        if not near.any():
            assert worn is fabric
            continue
        moved += 1
        if k % 5 == 0:  # the texture: grain and shading of the kinds stay far from the skin too
            texels = fabric_texture(worn, 64).reshape(-1, 3) / 255.0
            assert (delta_e(texels, skin) >= MIN_SKIN_DELTA_E / 2).all(), worn["kind"]
    assert moved > 20  # the draws do come near the skin without the guard


def test_a_patterned_fabrics_colours_stand_apart_from_its_ground():
    """Issue 40: a stripe, check or print drawn in a colour of nearly the ground's lightness
    vanishes in the renders. Every patterned fabric drawn keeps its other colours at least
    MIN_PATTERN_DELTA_L (CIELAB L*) from its ground, and its tile shows it: the tile's two tones
    differ by that much. The draw without the floor does come that close, and a colour far
    enough already is kept as it was."""
    from lgnprep.appearance.colour import rgb_to_lab
    from lgnprep.appearance.fabric import MIN_PATTERN_DELTA_L, PATTERNED, _lightness_apart, fabric_texture, sample_fabric

    lightness = lambda colour: float(rgb_to_lab(colour)[0])  # noqa: E731
    patterned = 0
    for seed in range(400):
        fabric = sample_fabric(np.random.default_rng(seed))
        if fabric["kind"] not in PATTERNED:
            continue
        patterned += 1
        ground = lightness(fabric["colours"][0])
        assert all(abs(lightness(c) - ground) >= MIN_PATTERN_DELTA_L - 1e-9 for c in fabric["colours"][1:])
    assert patterned > 150
    navy, black = [0.1, 0.1, 0.35], [0.05, 0.05, 0.05]
    assert abs(lightness(navy) - lightness(black)) < 20  # a draw that vanished
    lifted = _lightness_apart(black, navy)
    assert lightness(lifted) - lightness(black) >= MIN_PATTERN_DELTA_L
    assert np.argmax(lifted) == 2  # still blue
    white = [0.95, 0.95, 0.95]
    assert _lightness_apart(black, white) is white
    assert lightness(_lightness_apart(white, [0.9, 0.9, 0.8])) <= lightness(white) - MIN_PATTERN_DELTA_L  # darker where lighter cannot
    fabric = {"kind": "stripes", "roughness": 0.5, "seed": 1, "periods": 4, "across": False,
              "colours": [black, lifted, lifted]}
    tones = np.unique(rgb_to_lab(fabric_texture(fabric, 64).reshape(-1, 3) / 255.0)[:, 0].round(-1))
    assert tones.max() - tones.min() >= MIN_PATTERN_DELTA_L - 10


def test_combined_outfits_wear_fabrics_away_from_their_skin(combined):
    from lgnprep.appearance.colour import MIN_SKIN_DELTA_E, delta_e

    root, ids = combined
    for outfit in ids:
        meta = json.loads((root / "outfits" / outfit / "outfit.json").read_text())
        skin = meta["appearance"]["skin_rgb"]
        for layer in meta["layers"][1:]:
            if layer.get("fabric"):
                assert (delta_e(np.asarray(layer["fabric"]["colours"]), skin) >= MIN_SKIN_DELTA_E).all()
