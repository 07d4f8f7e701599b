"""Issue 40: skirts drawn by pattern programs from the body's measurements, meshed flat, sewn
round the body and draped (lgnprep/garments/design.py)."""

import json

import numpy as np
import pytest

from lgnprep.errors import LgnprepError

SPACING = 0.02


@pytest.fixture(scope="module")
def measure(making_body):
    from lgnprep.garments.design import Measurements

    return Measurements(making_body)


def _patterns(measure, seeds=(0, 1, 2)):
    from lgnprep.garments.design import SKIRT_SHAPES, sample_skirt, skirt_pattern

    return [(shape, seed, skirt_pattern(measure, sample_skirt(np.random.default_rng(seed), shape), SPACING))
            for shape in SKIRT_SHAPES for seed in seeds]


def test_the_measurements_are_the_bodys(measure, making_body):
    """Heights in the body's order; a girth is the perimeter of the convex hull of the body's
    cross-section at that height (checked on trimesh's section of it, scipy's hull)."""
    import trimesh

    assert measure.ankle_y < measure.knee_y < measure.crotch_y <= measure.hip_y < measure.waist_y
    assert 0.5 < measure.girth(measure.waist_y) < measure.girth(measure.hip_y) < 1.4
    section = trimesh.Trimesh(making_body.vertices, making_body.faces, process=False).section(
        plane_origin=[0.0, measure.heights[10], 0.0], plane_normal=[0.0, 1.0, 0.0])
    points = np.asarray(section.vertices)[:, [0, 2]]
    from scipy.spatial import ConvexHull

    assert measure.girth(measure.heights[10]) == pytest.approx(ConvexHull(points).area, rel=1e-9)  # 2-D: area is the perimeter


def test_outlines_are_sampled_evenly_and_stitched_edges_match(measure):
    """Every edge's points are evenly spaced (chords of one curve, within 0.1%), near the
    cloth's edge; a stitch's two edges are equal in length and sampled alike; the two waists
    make the body's waist girth and its ease."""
    from lgnprep.garments.design import WAIST_EASE, check_stitches

    for shape, seed, pattern in _patterns(measure):
        check_stitches(pattern)
        for panel in pattern.panels:
            for edge in panel.edges:
                steps = np.linalg.norm(np.diff(edge.points, axis=0), axis=1)
                if edge.kind in ("line", "arc"):  # one curve: even chords
                    assert steps.max() - steps.min() < 1e-3 * steps.mean(), (shape, edge.name)
                assert 0.6 * SPACING < steps.mean() < 1.5 * SPACING or len(steps) == 1
            outline = panel.outline
            area = 0.5 * np.sum(outline[:, 0] * np.roll(outline[:, 1], -1) - np.roll(outline[:, 0], -1) * outline[:, 1])
            assert area > 0, "counter-clockwise"
        # the top's waists (a waistband's, where there is one)
        top = [p for p in pattern.panels if p.name.startswith("band_")] or pattern.panels
        waists = sum(panel.edge("waist").length for panel in top)
        girth = measure.girth(pattern.design["waist_y"]) + WAIST_EASE
        assert waists == pytest.approx(girth, rel=2e-3), (shape, seed)
        assert len(pattern.panels) == (4 if pattern.design.get("band_height") else 2)


def test_a_stitch_of_unequal_edges_is_refused(measure):
    from dataclasses import replace

    from lgnprep.garments.design import check_stitches, line

    _, _, pattern = _patterns(measure, seeds=(0,))[0]
    back = pattern.panel("back")
    left = back.edge("left")
    longer = line("left", left.points[0], left.points[-1] + [0.0, -0.05], SPACING)
    edges = tuple(longer if edge.name == "left" else edge for edge in back.edges)
    broken = replace(pattern, panels=(pattern.panel("front"), replace(back, edges=edges)))
    with pytest.raises(LgnprepError, match=r"skirt: stitch front.right - back.left: .* cm in \d+ pieces against"):
        check_stitches(broken)


def test_panel_shapes_are_what_the_programs_say(measure):
    """Closed forms: an A-line or circle panel is a sector of an annulus (a circle skirt's two
    make a full circle: each spans 180 degrees), its area theta / 2 (r2^2 - r1^2); the straight
    skirt's hip row holds the hip girth and its ease; every skirt passes the hip."""
    for shape, seed, pattern in _patterns(measure):
        design, front = pattern.design, pattern.panel("front")
        if shape != "straight":
            r1, theta = front.rows["r1"], front.rows["theta"]
            r2 = r1 + design["length"]
            if shape == "circle":
                assert theta == pytest.approx(np.pi)
            outline = front.outline
            area = 0.5 * np.sum(outline[:, 0] * np.roll(outline[:, 1], -1) - np.roll(outline[:, 0], -1) * outline[:, 1])
            assert area == pytest.approx(theta / 2 * (r2 ** 2 - r1 ** 2), rel=2e-3)
            assert front.edge("hem").length == pytest.approx(theta * r2, rel=1e-3)
        hip_v = design.get("skirt_waist_y", design["waist_y"]) - measure.hip_y  # from the skirt's own waist
        from lgnprep.garments.design import row_width

        assert 2 * row_width(front, hip_v) >= measure.girth(measure.hip_y) + design["hip_ease"] - 1e-6, (shape, seed)


def test_a_panel_is_meshed_flat_in_even_triangles_keeping_its_outline(measure):
    from lgnprep.garments.design import mesh_panel
    from lgnprep.garments.fit import smallest_angles
    from lgnprep.geometry import mesh_topology

    for shape, _, pattern in _patterns(measure, seeds=(0,)):
        panel = pattern.panel("front")
        vertices, faces, index = mesh_panel(panel, SPACING)
        assert np.array_equal(vertices[index], panel.outline)  # exactly: the stitches' points are vertices
        first, second = vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]]
        area = 0.5 * (first[:, 0] * second[:, 1] - first[:, 1] * second[:, 0])
        assert (area > 0).all()
        outline = panel.outline
        polygon = 0.5 * np.sum(outline[:, 0] * np.roll(outline[:, 1], -1) - np.roll(outline[:, 0], -1) * outline[:, 1])
        assert area.sum() == pytest.approx(polygon, rel=1e-9)
        assert smallest_angles(np.c_[vertices, np.zeros(len(vertices))], faces).min() >= 10.0
        edges = np.linalg.norm(np.diff(vertices[faces][:, [0, 1, 2, 0]], axis=1), axis=2)
        assert 0.75 * SPACING < np.median(edges) < 1.3 * SPACING
        topology = mesh_topology(faces, len(vertices))
        assert topology.boundary_loops == 1 and topology.components == 1 and topology.boundary_edges == len(outline)


def test_a_skirt_is_sewn_round_the_body_into_one_tube(measure, making_body):
    """Sewn: one piece with two openings (waist and hem), its side seams welded point for point,
    nothing inside the body, the waist at the design's height, the rest shape its flat panels
    (an A-line, a cone's development, starts near rest: p95 of its stretch within 15%)."""
    from lgnprep.garments.cloth import waist_loop
    from lgnprep.garments.design import MIN_GAP, sew
    from lgnprep.garments.pattern import stretch_summary
    from lgnprep.geometry import mesh_topology, signed_distance

    for shape, _, pattern in _patterns(measure, seeds=(1,)):
        sewn = sew(pattern, measure, SPACING, shape)
        topology = mesh_topology(sewn.faces, len(sewn.vertices))
        assert (topology.components, topology.boundary_loops, topology.non_manifold_edges) == (1, 2, 0), shape
        side = sum(len(pattern.panel(a).edge(e).points) for (a, e), _ in pattern.stitches)
        # a waistband's side seams meet the skirt's at two points of four panels each, welded by
        # four stitches into one vertex: three removed
        assert sewn.stitched == side - (2 if pattern.design.get("band_height") else 0)
        assert signed_distance(making_body.vertices, making_body.faces, sewn.vertices).min() > MIN_GAP - 0.003
        waist = waist_loop(sewn.vertices, sewn.faces)
        assert np.allclose(sewn.vertices[waist, 1], pattern.design["waist_y"], atol=1e-9)
        assert sewn.pattern.shape == (len(sewn.faces), 3, 2) and sewn.panels.max() == len(pattern.panels) - 1
        if shape == "a_line":
            assert stretch_summary(sewn.vertices, sewn.faces, sewn.pattern)["p95"] < 1.15


def test_garments_synth_draws_designed_skirts_and_drapes_them(tmp_path):
    """``garments synth --patterns designed``: a library of three designed skirts, one of each
    silhouette (the shapes in turn over the library's skirts), each drawn, sewn, draped and
    checked with the cloth limits (the circle's batch allowed its longer settle), written with
    its readable pattern; its hem hangs where the program put it; its stitches are found again on
    the written garment and drawn on the library sheet; a second run resumes (nothing made again)."""
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.cloth import ClothConfig
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.pattern import flat_rim_turning_deg, stretch_summary
    from lgnprep.garments.show import library_sheet, stitch_names, stitches

    cloth = ClothConfig(edge=0.03, drape=DrapeSettings(max_seconds=3.0), patterns="designed")
    lines = []
    folders = synth_library(tmp_path / "lib", 0, count=3, cloth=cloth, variants=[("skirt", None)], log=lines.append)
    assert len(folders) == 3
    bands = []
    assert {load_garment(folder).meta["parameters"]["shape"] for folder in folders} == {"straight", "a_line", "circle"}
    for folder in folders:
        garment = load_garment(folder)
        params, cloth_report = garment.meta["parameters"], garment.meta["cloth"]
        assert params["pattern"] == "designed" and params["shape"] in ("straight", "a_line", "circle")
        sewing = json.loads((folder / "pattern.json").read_text())
        banded = params["band_height"] > 0.0  # a waistband: two more panels, four more stitches
        bands.append(banded)
        assert set(sewing["panels"]) == {"front", "back"} | ({"band_front", "band_back"} if banded else set())
        assert len(sewing["stitches"]) == (6 if banded else 2)
        assert sewing["stitches"][0] == [{"panel": "front", "edge": "right"}, {"panel": "back", "edge": "left"}]
        for panel in sewing["panels"].values():
            assert [edge["name"] for edge in panel["edges"]] == ["hem", "right", "waist", "left"]
        stretch = stretch_summary(garment.vertices, garment.faces, garment.pattern)
        assert stretch["p95"] <= 1.10 and stretch["max"] <= 2.0 and cloth_report["panels"] == len(sewing["panels"])
        assert cloth_report["penetration_before_set_off_m"] <= 0.004
        hem = garment.vertices[:, 1].min()
        assert abs(hem - sewing["design"]["hem_y"]) < 0.06, (params["shape"], hem, sewing["design"]["hem_y"])
        # the stitches, found again on the written garment: two side seams, each's two flat edges
        # equal in length (within 0.5%), named as the pattern file has them
        runs = stitches(garment.faces, garment.pattern)
        assert len(runs) == len(sewing["stitches"])
        for run in runs:
            one, other = (np.linalg.norm(run[:, k, 1] - run[:, k, 0], axis=1).sum() for k in (0, 1))
            assert abs(one - other) <= 0.005 * one and one > (0.02 if banded else 0.3)
        assert stitch_names(folder)[:2] == ["front.right = back.left", "front.left = back.right"]
        assert len(stitch_names(folder)) == len(sewing["stitches"])
        # smooth outlines: on the flat panels, only their 4 corners each turn by more than 30 degrees
        assert (flat_rim_turning_deg(garment.pattern) > 30.0).sum() == 4 * len(sewing["panels"])
    assert library_sheet(tmp_path / "lib", tmp_path / "sheet.png") == 3 and (tmp_path / "sheet.png").stat().st_size > 0
    assert any(bands) and not all(bands), bands  # skirts with a waistband and without
    again = []
    synth_library(tmp_path / "lib", 0, count=3, cloth=cloth, variants=[("skirt", None)], log=again.append)
    assert sum("done already" in line for line in again) == 3


@pytest.mark.parametrize("phenotype", [{"gender": 0.0, "weight": 0.7, "height": 0.3},
                                       {"gender": 1.0, "weight": 0.3, "height": 0.7, "muscle": 0.7},
                                       {"age": 0.7, "proportions": 0.35, "weight": 0.6}])
def test_the_waist_sits_at_the_bodys_waist_on_other_bodies(phenotype):
    """Over other phenotypes, every shape's waist lies within 3 cm of the body's natural waist
    (the spine03 joint's height), the skirt is sewn clear of the body, and its hip row holds
    that body's hip girth."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.cloth import waist_loop
    from lgnprep.garments.design import SKIRT_SHAPES, Measurements, row_width, sample_skirt, sew, skirt_pattern
    from lgnprep.garments.synth import MAKING_POSE, Landmarks
    from lgnprep.geometry import signed_distance

    body = make_body(phenotype, pose=MAKING_POSE)
    measure = Measurements(body)
    natural = Landmarks.from_body(body).waist_y
    for k, shape in enumerate(SKIRT_SHAPES):
        pattern = skirt_pattern(measure, sample_skirt(np.random.default_rng(10 + k), shape), 0.03)
        sewn = sew(pattern, measure, 0.03, shape)
        waist = sewn.vertices[waist_loop(sewn.vertices, sewn.faces), 1]
        assert np.abs(waist - natural).max() <= 0.03, (shape, waist.mean() - natural)
        assert signed_distance(body.vertices, body.faces, sewn.vertices).min() > 0.004
        hip_v = pattern.design["waist_y"] - measure.hip_y
        assert 2 * row_width(pattern.panel("front"), hip_v) >= measure.girth(measure.hip_y)


def test_the_sewn_panels_and_the_drape_differ_and_a_drape_that_returns_them_fails(making_body, measure):
    """The 3-D shape is the drape's: a drape that hands back the sewn panels as they were placed,
    claiming to have settled, is refused (not at rest: an A-line, a cone's development, starts
    near its rest shape and still falls into folds); the real drape moves them."""
    from lgnprep.garments import drape as drape_module
    from lgnprep.garments.cloth import ClothConfig, finish_cloth
    from lgnprep.garments.design import designed_cut, sample_skirt
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.engine import at_rest

    cloth = ClothConfig(edge=0.03, drape=DrapeSettings(max_seconds=3.0))
    cut = designed_cut(making_body, measure, "skirt", sample_skirt(np.random.default_rng(4), "a_line"), 0.03, "skirt")
    settled = {"settled_fraction": 1.0, "simulated_seconds": 1.0, "settings": cloth.drape.as_dict(), "seam_edges": 1}
    rest = at_rest(cut.scene(cut.vertices, making_body), cloth.drape)
    with pytest.raises(LgnprepError, match=r"skirt: rejected after draping: .*not at rest"):
        finish_cloth(cut, cut.vertices.copy(), settled, rest, making_body, cloth, "skirt")
    draped, report = drape_module.drape(*cut.drape_item(making_body), cloth.drape)
    assert np.median(np.linalg.norm(draped - cut.vertices, axis=1)) > 0.005
    finish_cloth(cut, draped, report, at_rest(cut.scene(draped, making_body), cloth.drape), making_body, cloth, "skirt")


def test_the_rim_turning_angle_of_a_regular_polygon_and_of_a_sawtooth():
    """The rim measure (:func:`lgnprep.garments.pattern.rim_turning_deg`) on closed forms: a
    tube's rims are regular 40-gons, turning 9 degrees at every vertex; raise every other point
    of one rim by 1 cm (a sawtooth) and it turns by 47 degrees at each of them."""
    from lgnprep.garments.pattern import rim_turning_deg
    from tests.garments.test_fit import _tube

    vertices, faces = _tube(around=40, up=2)
    angles = rim_turning_deg(vertices, faces)
    assert len(angles) == 80 and np.allclose(angles, 9.0)
    saw = vertices.copy()
    saw[:40:2, 1] += 0.01
    side, rise = 2 * 0.15 * np.sin(np.pi / 40), 0.01  # the 40-gon's side; the tooth
    # at a raised point: in along the side and up, out along the next side (9 degrees on) and down
    tooth = np.degrees(np.arccos((side ** 2 * np.cos(np.radians(9.0)) - rise ** 2) / (side ** 2 + rise ** 2)))
    sawed = rim_turning_deg(saw, faces)
    assert tooth == pytest.approx(46.8, abs=0.1)
    assert sawed.max() == pytest.approx(tooth, rel=1e-6) and sawed.min() == pytest.approx(9.0)  # the other rim


def test_stitch_names_read_a_strangers_pattern_file_or_nothing(tmp_path):
    """``garments show`` reads the stitches' names from a garment's pattern.json: odd characters
    are dropped, and a file that is not one (garbage, wrong types, a link) gives no names."""
    from lgnprep.garments.show import stitch_names

    good = {"stitches": [[{"panel": "front\n<b>", "edge": "right"}, {"panel": "back", "edge": "left/../x"}]]}
    (tmp_path / "pattern.json").write_text(json.dumps(good))
    assert stitch_names(tmp_path) == ["frontb.right = back.leftx"]
    for bad in ("not json {", json.dumps({"stitches": 3}), json.dumps([1, 2]), json.dumps({"stitches": [[1, 2]]})):
        (tmp_path / "pattern.json").write_text(bad)
        assert stitch_names(tmp_path) == []
    (tmp_path / "pattern.json").unlink()
    (tmp_path / "elsewhere.json").write_text(json.dumps(good))
    (tmp_path / "pattern.json").symlink_to(tmp_path / "elsewhere.json")
    assert stitch_names(tmp_path) == []


def test_a_batch_holding_a_circle_skirt_may_drape_longer():
    """The circle skirt's flutes settle late (3.8 s at 2 cm): a batch holding one drapes up to
    SETTLE_SECONDS; a batch without one keeps the library's settings, the very same object."""
    from lgnprep.garments.build import batch_settings
    from lgnprep.garments.cloth import Cut
    from lgnprep.garments.design import SETTLE_SECONDS
    from lgnprep.garments.drape import DrapeSettings

    settings = DrapeSettings(max_seconds=3.0)
    plain = Cut(*(np.zeros((0, 3)),) * 5)
    circle = Cut(*(np.zeros((0, 3)),) * 5, drape_seconds=SETTLE_SECONDS["circle"])
    assert batch_settings(settings, [plain, plain]) is settings
    longer = batch_settings(settings, [plain, circle])
    assert longer.max_seconds == SETTLE_SECONDS["circle"] > settings.max_seconds
    assert longer.as_dict() == dict(settings.as_dict(), max_seconds=SETTLE_SECONDS["circle"])
    assert batch_settings(DrapeSettings(max_seconds=8.0), [circle]).max_seconds == 8.0


def test_a_librarys_skirts_take_the_shapes_in_turn():
    """Three or more skirts in a library take the three shapes in turn, in the order of their
    strata; a lone skirt's shape is drawn; a shape asked for is kept."""
    from lgnprep.garments.design import SKIRT_SHAPES, sample_skirt

    shapes = [sample_skirt(np.random.default_rng(7), stratum=(k, 4))["shape"] for k in range(4)]
    assert shapes == [*SKIRT_SHAPES, SKIRT_SHAPES[0]]
    drawn = {sample_skirt(np.random.default_rng(seed), stratum=(0, 1))["shape"] for seed in range(20)}
    assert drawn == set(SKIRT_SHAPES)
    assert sample_skirt(np.random.default_rng(7), "circle", stratum=(0, 4))["shape"] == "circle"


def test_a_remesh_is_the_same_whatever_meshlab_ran_before(measure):
    """pymeshlab keeps a filter's parameters from its last call in the process: after an isotropic
    remesh with ``collapseflag=False`` (``mesh_panel``'s second try at a sharp corner), a remesh that
    did not pass the flag ran without collapses (an imported shirt's fit: 8,892 faces instead of
    2,220). Both remeshes pass every flag, so they give the same triangles before and after."""
    import pymeshlab
    import trimesh

    from lgnprep.garments.cloth import remesh
    from lgnprep.garments.design import mesh_panel, sample_skirt, skirt_pattern

    sphere = trimesh.creation.icosphere(3, radius=0.2)
    panel = skirt_pattern(measure, sample_skirt(np.random.default_rng(0), "a_line"), SPACING).panel("front")
    first = remesh(sphere.vertices, sphere.faces, 0.03), mesh_panel(panel, SPACING)
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(sphere.vertices, sphere.faces.astype(np.int32)))
    meshes.meshing_isotropic_explicit_remeshing(targetlen=pymeshlab.PureValue(0.03), iterations=1, featuredeg=30,
                                                collapseflag=False)
    again = remesh(sphere.vertices, sphere.faces, 0.03), mesh_panel(panel, SPACING)
    for one, other in zip(first, again):
        assert all(np.array_equal(a, b) for a, b in zip(one, other))
