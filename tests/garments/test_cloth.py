"""Cloth garments (issue 27): patterns laid flat, draped by newton's Style3D cloth, checked.

Small garments (4-5 cm edges) and short drapes keep these to a minute or two on 2 cores.
"""

import json

import numpy as np
import pytest

from lgnprep.geometry.shapes import open_tube

pytest.importorskip("newton", reason="the cloth tests need newton (pip install -e '.[test]')")

EDGE = 0.045


def _stretch_by_hand(vertices, faces, pattern):
    """Each face edge's 3-D length over its flat length, one edge at a time (no shared code)."""
    ratios = []
    for face, flat in zip(faces, pattern):
        for k in range(3):
            a, b = face[k], face[(k + 1) % 3]
            ratios.append(np.linalg.norm(vertices[a] - vertices[b]) / np.linalg.norm(flat[k] - flat[(k + 1) % 3]))
    return np.array(ratios)


def test_a_cylinder_lies_flat_without_stretch():
    """An open tube cut into front and back is developable: its flat panels keep every edge
    length, and they are plane pieces of the tube's half circumference by its height."""
    from lgnprep.garments.pattern import edge_stretch, flatten

    vertices, faces = open_tube(0.15, 0.4, 48, 12)
    panels = (vertices[faces].mean(axis=1)[:, 2] > 0).astype(np.int64)
    pattern = flatten(vertices, faces, panels)
    ratio = edge_stretch(vertices, faces, pattern)
    assert np.abs(ratio - 1).max() < 2e-3, np.abs(ratio - 1).max()
    assert np.allclose(ratio, _stretch_by_hand(vertices, faces, pattern))
    for panel in (0, 1):  # each half tube keeps its area: 0.4 m by half the polygon's perimeter
        flat = pattern[panels == panel]
        ab, ac = flat[:, 1] - flat[:, 0], flat[:, 2] - flat[:, 0]
        flat_area = 0.5 * np.abs(ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]).sum()
        tri = vertices[faces[panels == panel]]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
        assert flat_area == pytest.approx(area, rel=2e-3)
    assert area * 2 == pytest.approx(0.4 * 48 * 2 * 0.15 * np.sin(np.pi / 48), rel=1e-9)
    # laid upright, as a tailor lays a piece: +v runs up the body
    assert np.corrcoef(pattern[..., 1].ravel(), vertices[faces][..., 1].ravel())[0, 1] > 0.999


def _smallest_angles(vertices, faces):
    corners = vertices[faces]
    angles = []
    for k in range(3):
        u, w = corners[:, (k + 1) % 3] - corners[:, k], corners[:, (k + 2) % 3] - corners[:, k]
        cosine = np.einsum("ij,ij->i", u, w) / np.linalg.norm(u, axis=1) / np.linalg.norm(w, axis=1)
        angles.append(np.degrees(np.arccos(np.clip(cosine, -1, 1))))
    return np.min(angles, axis=0)


def test_panels_are_discs_without_slivers(making_body):
    """The remesh leaves no sliver: the shells' cut openings have corners with edges of 0.1-1 mm,
    which the isotropic remesh alone keeps (angles down to 0.3 degrees)."""
    from lgnprep.garments.build import garment_parameters
    from lgnprep.garments.cloth import SHORT_EDGE, remesh
    from lgnprep.garments.pattern import MIN_PANEL_FACES, _is_disc, _submesh, panel_labels
    from lgnprep.garments.synth import BodyDistance, Landmarks, synthesize

    distance = BodyDistance(making_body, spacing=0.02)
    marks = Landmarks.from_body(making_body)
    for category, variant, count in (("skirt", None, 4), ("pant", "long", 4), ("shirt", "long", 6)):
        params = garment_parameters(category, variant, 11, 0, distance.spacing, cloth=True)
        shell = synthesize(making_body, distance, params)
        vertices, faces = remesh(*shell, EDGE)
        edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
        lengths = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
        assert lengths.min() >= SHORT_EDGE * EDGE and _smallest_angles(vertices, faces).min() > 10.0, category
        panels = panel_labels(vertices, faces, category, marks)
        assert panels.max() + 1 >= count, (category, np.bincount(panels))
        for panel in range(panels.max() + 1):
            sub_v, sub_f = _submesh(vertices, faces[panels == panel])
            assert len(sub_f) >= MIN_PANEL_FACES and _is_disc(sub_f, len(sub_v)), (category, panel)


@pytest.fixture(scope="module")
def cloth_library(tmp_path_factory, anny_available):
    """A skirt and a shirt cut from the offset shell's patterns and draped, in a fresh drape cache:
    the shell's path (``patterns="shell"``), which these tests and the layered drape's were
    measured on; the designed garments' drapes are tests/garments/test_design*.py's."""
    import os

    from lgnprep.garments.build import synth_library
    from lgnprep.garments.cloth import ClothConfig
    from lgnprep.garments.drape import DrapeSettings

    root = tmp_path_factory.mktemp("cloth")
    previous = os.environ.get("LGNPREP_CACHE_DIR")
    cache = root / "cache"
    os.environ["LGNPREP_CACHE_DIR"] = str(cache)
    try:
        # the body model's own cache stays where it is: link it into the fresh cache folder
        from lgnprep.body.anny_body import cache_dir

        real = (os.path.expanduser(previous) if previous else os.path.expanduser("~/.cache/lgnprep"))
        cache.mkdir()
        if os.path.isdir(os.path.join(real, "anny")):
            (cache / "anny").symlink_to(os.path.join(real, "anny"))
        assert cache_dir() == cache
        config = ClothConfig(edge=EDGE, drape=DrapeSettings(max_seconds=2.0), patterns="shell")
        messages = []
        folders = synth_library(root / "lib", seed=3, spacing=0.02, cloth=config, log=messages.append,
                                variants=[("skirt", None), ("shirt", "short")])
        yield root, folders, config, messages
    finally:
        if previous is None:
            os.environ.pop("LGNPREP_CACHE_DIR", None)
        else:
            os.environ["LGNPREP_CACHE_DIR"] = previous


def test_library_garments_are_settled_cloth_within_the_limits(cloth_library):
    from lgnprep.garments.cloth import LIMITS
    from lgnprep.garments.library import load_garment
    from lgnprep.geometry import signed_distance
    from lgnprep.geometry.triangles import self_intersecting_faces
    from lgnprep.body.anny_body import make_body

    _, folders, _, messages = cloth_library
    assert [f.name for f in folders] == ["skirt_00", "shirt_short_00"], messages
    for folder in folders:
        garment = load_garment(folder)
        cloth = garment.meta["cloth"]
        assert garment.meta["pattern"] == "pattern.npy"
        assert garment.pattern.shape == (len(garment.faces), 3, 2)
        assert np.array_equal(garment.uv, garment.pattern.astype(np.float32))  # the fabric follows the panels
        ratio = _stretch_by_hand(garment.vertices, garment.faces, garment.pattern)
        assert cloth["stretch"]["median"] == pytest.approx(np.median(ratio), abs=1e-9)
        assert cloth["stretch"]["p95"] == pytest.approx(np.percentile(ratio, 95), abs=1e-9)
        assert cloth["stretch"]["max"] == pytest.approx(ratio.max(), abs=1e-9) and ratio.max() <= LIMITS["stretch_max"]
        assert LIMITS["stretch_median"][0] <= np.median(ratio) <= LIMITS["stretch_median"][1]
        assert np.percentile(ratio, 95) <= LIMITS["stretch_p95"]
        body = make_body(garment.meta["body"]["phenotype"], garment.meta["body"]["pose"])
        assert signed_distance(body.vertices, body.faces, garment.vertices).min() >= 0
        assert self_intersecting_faces(garment.vertices, garment.faces) == 0
        assert cloth["drape"]["settled_fraction"] >= LIMITS["settled_fraction"]
        assert cloth["drape"]["speed_at_stop_m_s"]["median"] < 0.02


def test_the_skirt_hangs_from_its_waist_and_the_drape_moved_it(cloth_library):
    from lgnprep.garments.cloth import waist_loop
    from lgnprep.garments.library import load_garment

    _, folders, _, _ = cloth_library
    skirt = load_garment(folders[0])
    assert skirt.meta["cloth"]["drape"]["pinned_vertices"] == len(waist_loop(skirt.vertices, skirt.faces))
    cut = skirt.meta["cloth"]["stretch_before_drape"]
    assert cut != skirt.meta["cloth"]["stretch"]  # the drape changed the cloth's shape
    rest = skirt.meta["cloth"]["rest_check"]  # and it hangs at rest: started again, it stays
    assert rest["rest_fraction"] >= 0.95 and rest["rest_drift_max_m"] < 0.01


def test_a_rerun_hits_the_drape_cache_and_skips(cloth_library):
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.drape import cached_keys

    root, folders, config, _ = cloth_library
    keys = cached_keys()
    assert len(keys) >= 2
    messages = []
    again = synth_library(root / "lib", seed=3, spacing=0.02, cloth=config, log=messages.append,
                          variants=[("skirt", None), ("shirt", "short")])
    assert again == folders and all("skipped" in m for m in messages if m.strip().startswith(("skirt", "shirt")))
    fresh = synth_library(root / "lib2", seed=3, spacing=0.02, cloth=config, log=messages.append,
                          variants=[("skirt", None), ("shirt", "short")])
    assert "(hit, 2 draped together)" in " ".join(messages)
    assert cached_keys() == keys
    assert [(f / "mesh.ply").read_bytes() for f in fresh] == [(f / "mesh.ply").read_bytes() for f in folders]
    assert json.loads((root / "lib" / "rejected.json").read_text()) == {}


def test_a_resumed_library_drapes_its_batch_whole_and_gives_the_same_garment(cloth_library, tmp_path, monkeypatch):
    """The two garments share one model. With the shirt made and the skirt's folder gone, a
    rerun (no cache) drapes the batch whole again: the skirt comes out byte for byte as in the
    full run, and the shirt's files are not written again."""
    import shutil

    from lgnprep.garments.build import synth_library

    root, folders, config, _ = cloth_library
    library = tmp_path / "lib"
    shutil.copytree(root / "lib", library)
    shutil.rmtree(library / "skirt_00")
    shirt = library / "shirt_short_00" / "mesh.ply"
    written = shirt.stat().st_mtime_ns
    monkeypatch.setenv("LGNPREP_CACHE_DIR", str(tmp_path / "empty-cache"))
    (tmp_path / "empty-cache").mkdir()
    if (root / "cache" / "anny").exists():  # the body model's cache, not the drapes'
        (tmp_path / "empty-cache" / "anny").symlink_to((root / "cache" / "anny").resolve())
    messages = []
    again = synth_library(library, seed=3, spacing=0.02, cloth=config, log=messages.append,
                          variants=[("skirt", None), ("shirt", "short")])
    assert [f.name for f in again] == ["skirt_00", "shirt_short_00"]
    assert "(miss, 2 draped together)" in " ".join(messages), messages
    assert (library / "skirt_00" / "mesh.ply").read_bytes() == (folders[0] / "mesh.ply").read_bytes()
    assert shirt.stat().st_mtime_ns == written


def test_a_seed_drapes_to_the_same_garment_twice(cloth_library, making_body):
    """Two simulations of the same cloth (no cache) give the same vertices to the bit."""
    from lgnprep.garments.drape import simulate
    from lgnprep.garments.library import load_garment

    _, folders, config, _ = cloth_library
    skirt = load_garment(folders[0])
    settings = type(config.drape)(max_seconds=0.2, min_seconds=0.2)
    first, _ = simulate(skirt.vertices, skirt.faces, skirt.pattern, np.zeros(0, np.int64), making_body.vertices,
                        making_body.faces, settings)
    second, _ = simulate(skirt.vertices, skirt.faces, skirt.pattern, np.zeros(0, np.int64), making_body.vertices,
                         making_body.faces, settings)
    assert np.array_equal(first, second)


def test_cloth_pushed_into_the_body_ends_outside_it(cloth_library, making_body):
    """The skirt's front pushed 8 mm into the body before the drape: the cloth engine's body
    contact brings it out (without the final set-off doing the work) and the stretch holds."""
    from lgnprep.garments.cloth import waist_loop
    from lgnprep.garments.drape import simulate
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.pattern import stretch_summary
    from lgnprep.geometry import signed_distance

    _, folders, config, _ = cloth_library
    skirt = load_garment(folders[0])
    body = making_body
    depth = signed_distance(body.vertices, body.faces, skirt.vertices)
    vertices = skirt.vertices.copy()
    hip_y = vertices[:, 1].max() - 0.12
    front = (vertices[:, 2] > 0.05) & (np.abs(vertices[:, 1] - hip_y) < 0.05)
    vertices[front, 2] -= depth[front] + 0.008  # 8 mm inside the body
    assert signed_distance(body.vertices, body.faces, vertices).min() < -0.005
    draped, _ = simulate(vertices, skirt.faces, skirt.pattern, waist_loop(vertices, skirt.faces), body.vertices,
                         body.faces, type(config.drape)(max_seconds=1.0))
    after = signed_distance(body.vertices, body.faces, draped)
    assert np.mean(after < 0) < 0.002, f"{np.sum(after < 0)} vertices still inside"
    assert after.min() > -0.004
    assert stretch_summary(draped, skirt.faces, skirt.pattern)["p95"] < 1.1


def test_the_library_sheet_shows_the_panels(cloth_library, tmp_path):
    from lgnprep.garments.show import library_sheet

    root, folders, _, _ = cloth_library
    assert library_sheet(root / "lib", tmp_path / "sheet.png") == len(folders)
    assert (tmp_path / "sheet.png").stat().st_size > 10_000


def test_seams_are_found_where_the_faces_of_an_edge_lie_on_different_panels():
    """Two squares of two triangles each, side by side and sewn along x = 1: the bending
    stencils across the sewn edge are the seam, those across each square's diagonal are not."""
    from lgnprep.garments.engine import panel_points, seam_edges

    faces = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]])
    pattern = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]],  # panel A
                        [[5, 0], [6, 0], [6, 1]], [[5, 0], [6, 1], [5, 1]]], float)  # panel B, elsewhere
    _, panel_indices = panel_points(pattern)
    # stencils (opposite, opposite, edge, edge): the diagonals 0-4 and 1-5, the seam 1-4
    stencils = np.array([[1, 3, 0, 4], [2, 4, 1, 5], [0, 5, 1, 4], [-1, 0, 3, 4]])
    assert seam_edges(stencils, faces, panel_indices).tolist() == [False, False, True, False]


# ----- outfits draped as outfits (issue 39) ----------------------------------------------------
SHIRT_ALONE = """
combinations:
  - name: shirt
    layers: [shirt]
"""


@pytest.fixture(scope="module")
def shirt_job(cloth_library, tmp_path_factory):
    """The shirt on a heavier, taller body than the one it was made on, in the walk pose, posed as
    the paper does (skinned, untangled)."""
    from lgnprep.outfits.plan import parse_body_params, plan_specs
    from lgnprep.outfits.posing import Posing, pose_job

    root, _, _, _ = cloth_library
    rules = tmp_path_factory.mktemp("shirt") / "rules.yaml"
    rules.write_text(SHIRT_ALONE)
    specs = plan_specs(root / "lib", ["walk"], 1, 2, parse_body_params("weight=0.65,height=0.6"), rules,
                       log=lambda message: None)
    return pose_job(specs[0], Posing())


def test_an_outfit_drapes_in_its_pose_on_its_graded_pattern(shirt_job):
    """``posing: drape``: the shirt draped on the outfit's body in its pose from its graded pattern:
    within the cloth limits against that pattern (stretch by hand here), nothing inside the body
    before the set-off, at rest when started again, moved by the drape, and the last guard's
    correction moved it by at most 3 cm (measured: 2.0 cm; issue 39's target, 2 cm over the demo,
    is not met yet)."""
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.outfits.combine import correct_outfit
    from lgnprep.outfits.layered import OUTFIT_LIMITS

    vertices, record = correct_outfit(shirt_job, drape=DrapeSettings(max_seconds=2.5))
    assert record["posing"] == "drape" and record["drape"]["problems"] == [], record["reason"]
    layer = shirt_job.layers[1]
    pattern, graded = layer["pattern"]
    assert graded and not np.array_equal(pattern, load_garment_of(layer).pattern)  # graded for this body
    ratio = _stretch_by_hand(vertices[1], layer["faces"], pattern)  # as written, after the last guard
    low, high = OUTFIT_LIMITS["stretch_median"]
    assert low <= np.median(ratio) <= high and np.percentile(ratio, 95) <= OUTFIT_LIMITS["stretch_p95"]
    written = record["drape"]["layers"][1]["written_stretch"]
    assert written["max"] == pytest.approx(ratio.max(), rel=1e-9)
    assert (record["status"] == "ok") == (ratio.max() <= OUTFIT_LIMITS["stretch_max"]), record["reason"]
    skinned = _stretch_by_hand(layer["vertices"], layer["faces"], pattern)
    assert np.percentile(skinned, 95) > np.percentile(ratio, 95)  # the drape took out what skinning put in
    checked = record["drape"]["layers"][1]
    assert checked["penetration_before_set_off_m"] <= OUTFIT_LIMITS["penetration_before_set_off_m"]
    assert checked["rest_check"]["rest_fraction"] >= OUTFIT_LIMITS["rest_fraction"]
    assert record["displacement"]["max_m"] <= 0.03
    assert np.abs(vertices[1] - layer["vertices"]).max() > 0.005


def load_garment_of(layer):
    from lgnprep.garments.library import load_garment

    return load_garment(layer["library_path"])


def test_a_drape_that_returns_its_start_is_rejected(shirt_job, monkeypatch):
    """The layered drape replaced by one that hands back its start (the skinned, corrected shirt
    on another pose and body) and reports itself settled: the checks, which do not trust the
    simulation's report, reject it."""
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.outfits import combine

    def no_op(scene, settings, log=None):
        report = {"settled": True, "settled_fraction": 1.0, "simulated_seconds": 1.0}
        return [c.vertices.copy() for c in scene.cloths], report

    monkeypatch.setattr(combine, "drape_layers", no_op)
    _, record = combine.correct_outfit(shirt_job, drape=DrapeSettings(max_seconds=1.5))
    assert record["status"] == "rejected"
    assert "not at rest" in record["reason"], record["reason"]


def _plan_one(cloth_library, folder, rules_text, pose, seed, body):
    """The first outfit the rules ``rules_text`` draw from the test library, in ``pose`` on
    ``body`` (body parameters), not yet posed."""
    from lgnprep.outfits.plan import parse_body_params, plan_specs

    root, _, _, _ = cloth_library
    rules = folder / "rules.yaml"
    rules.write_text(rules_text)
    return plan_specs(root / "lib", [pose], 1, seed, parse_body_params(body), rules, log=lambda message: None)[0]


def _making(spec):
    """The outfit of ``spec`` draped in the making pose (the T-pose) on its body, inside out."""
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.outfits.combine import making_drape

    making, _, _ = making_drape(spec, clearance=0.003, max_iterations=60, rings=6,
                                reject_self_intersections=True, drape=DrapeSettings(max_seconds=2.5))
    return making


@pytest.fixture(scope="module")
def walk_spec(cloth_library, tmp_path_factory):
    """The shirt alone on a heavier, taller body than the one it was made on, in the walk pose
    (not yet posed)."""
    return _plan_one(cloth_library, tmp_path_factory.mktemp("walk"), SHIRT_ALONE, "walk", 2, "weight=0.65,height=0.6")


@pytest.fixture(scope="module")
def walk_making(walk_spec):
    """That outfit draped in the making pose (the T-pose) on its body."""
    return _making(walk_spec)


def test_an_outfit_is_draped_into_its_pose_by_moving_its_body(walk_spec, walk_making):
    """The shirt draped in the T-pose, then carried into the walk by its body moving there over a
    simulated second, settled, and checked on the posed body: within the cloth limits against its
    graded pattern (the drape; as written, after the guard, the median and p95 by hand), nothing
    in the body before the set-off, at rest when started again; far from the skinned start (the
    drape made it, not the skinning) and from the T-pose drape."""
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.outfits.combine import MOTION_SECONDS, correct_outfit
    from lgnprep.outfits.layered import OUTFIT_LIMITS
    from lgnprep.outfits.posing import Posing, pose_job

    assert walk_making is not None and walk_making["problems"] == [], walk_making["problems"]
    job = pose_job(walk_spec, Posing())
    vertices, record = correct_outfit(job, drape=DrapeSettings(max_seconds=2.5), making=walk_making)
    drape = record["drape"]
    assert drape["from_pose"] == "t_pose" and drape["stages"][0]["body_motion_seconds"] == MOTION_SECONDS
    assert drape["problems"] == [], drape["problems"]  # every cloth check of the drape passes
    # what keeps it from being written at these 4.5 cm faces is the last guard: it lifts the faces
    # the body's arm pokes through (the cloth's vertices are all outside it) and stretches a face
    # past twice its length (issue 39: open)
    assert record["status"] == "ok" or all("as written" in reason for reason in record["reason"].split("; "))
    layer = job.layers[1]
    ratio = _stretch_by_hand(vertices[1], layer["faces"], layer["pattern"][0])  # as written
    low, high = OUTFIT_LIMITS["stretch_median"]
    assert low <= np.median(ratio) <= high and np.percentile(ratio, 95) <= OUTFIT_LIMITS["stretch_p95"]
    assert drape["layers"][1]["stretch"]["max"] <= OUTFIT_LIMITS["stretch_max"]
    checked = drape["layers"][1]
    assert checked["penetration_before_set_off_m"] <= OUTFIT_LIMITS["penetration_before_set_off_m"]
    assert checked["rest_check"]["rest_fraction"] >= OUTFIT_LIMITS["rest_fraction"]
    assert np.abs(vertices[1] - layer["skinned"]).max() > 0.01
    assert np.abs(vertices[1] - walk_making["vertices"][1]).max() > 0.05  # it moved with the arms


def test_a_drape_into_the_pose_that_returns_its_start_is_rejected(walk_spec, walk_making, monkeypatch):
    """The motion's simulation replaced by one that hands back its start (the T-pose drape) and
    reports it settled: the checks on the posed body reject it."""
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.outfits import combine
    from lgnprep.outfits.posing import Posing, pose_job

    def no_op(scenes, settings, log=None, relax=None):
        report = {"settled": True, "settled_fraction": 1.0, "simulated_seconds": 1.0}
        return [[c.vertices.copy() for c in scene.cloths] for scene in scenes], [dict(report) for _ in scenes]

    monkeypatch.setattr(combine, "simulate_scenes", no_op)
    _, record = combine.correct_outfit(pose_job(walk_spec, Posing()), drape=DrapeSettings(max_seconds=1.5),
                                       making=walk_making)
    assert record["status"] == "rejected"
    assert "not at rest" in record["reason"] or "inside the body" in record["reason"], record["reason"]


SHIRT_UNDER_SKIRT = """
combinations:
  - name: shirt_skirt
    layers: [shirt, skirt]
"""


@pytest.fixture(scope="module")
def tucked_spec(cloth_library, tmp_path_factory):
    """The shirt tucked under the skirt on the default body, in the rest pose (not yet posed)."""
    return _plan_one(cloth_library, tmp_path_factory.mktemp("tucked"), SHIRT_UNDER_SKIRT, "rest", 0, "default")


@pytest.fixture(scope="module")
def tucked_making(tucked_spec):
    """That outfit draped in the making pose (the T-pose), inside out."""
    return _making(tucked_spec)


def test_a_layered_outfit_is_carried_into_its_pose_together_first(tucked_spec, tucked_making):
    """The shirt under the skirt, as draped on one another in the T-pose, is carried into the
    rest pose together by the moving body first: one model with both garments. In this 4.5 cm
    cloth the shirt goes on moving where it lies between the body and the skirt's held waist
    (measured: 81% of the vertices under 2 cm/s after 3.5 s; let go, the waist falls and the
    shirt comes to rest), and the rest check, which does not trust the simulation's report,
    says so: the outfit is draped again in stages, and the record keeps why. (The demo's 3 cm
    shirt-under-skirt outfits and a [shirt, pant, coat] outfit pass together: docs/outfits.md.)"""
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.outfits import combine
    from lgnprep.outfits.posing import Posing, pose_job

    assert tucked_making is not None and tucked_making["problems"] == [], tucked_making["problems"]
    job = pose_job(tucked_spec, Posing())
    assert [layer["category"] for layer in job.layers] == ["body", "shirt", "skirt"]
    calls = []
    simulate = combine.simulate_scenes

    def spy(scenes, settings, *args, **kwargs):
        calls.append([len(scene.cloths) for scene in scenes])
        return simulate(scenes, settings, *args, **kwargs)

    combine.simulate_scenes = spy
    try:
        _, record = combine.correct_outfit(job, drape=DrapeSettings(max_seconds=2.5), making=tucked_making)
    finally:
        combine.simulate_scenes = simulate
    drape = record["drape"]
    assert calls[0] == [2]  # the outfit together, the shirt and the skirt in one scene
    assert drape["carried"] == "in stages" and calls[1] == [1, 1], drape.get("together_problems")
    assert any(p.startswith("not at rest") for p in drape["together_problems"]), drape["together_problems"]


def test_an_outfit_that_fails_together_is_draped_again_in_stages(tucked_spec, tucked_making, monkeypatch):
    """The motion's simulation replaced by one that hands back its start (the T-pose drape on
    the posed body) and reports it settled: the together drape fails its checks, is recorded
    (``together_problems``), the stages are tried, and they fail too."""
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.outfits import combine
    from lgnprep.outfits.posing import Posing, pose_job

    calls = []

    def no_op(scenes, settings, log=None, relax=None):
        calls.append([len(scene.cloths) for scene in scenes])
        report = {"settled": True, "settled_fraction": 1.0, "simulated_seconds": 1.0}
        return [[c.vertices.copy() for c in scene.cloths] for scene in scenes], [dict(report) for _ in scenes]

    monkeypatch.setattr(combine, "simulate_scenes", no_op)
    monkeypatch.setattr(combine, "drape_layers", lambda scene, settings, log=None: (
        [c.vertices.copy() for c in scene.cloths], {"settled": True, "settled_fraction": 1.0, "simulated_seconds": 1.0}))
    _, record = combine.correct_outfit(pose_job(tucked_spec, Posing()), drape=DrapeSettings(max_seconds=1.5),
                                       making=tucked_making)
    drape = record["drape"]
    assert calls[0] == [2] and calls[1] == [1, 1]  # the outfit together, then each garment alone
    assert drape["carried"] == "in stages" and drape["together_problems"], drape
    assert any("not at rest" in p or "inside the body" in p for p in drape["together_problems"])
    assert record["status"] == "rejected"
