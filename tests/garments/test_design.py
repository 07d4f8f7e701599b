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
        waists = sum(panel.edge("waist").length for panel in pattern.panels)
        girth = measure.girth(pattern.design["waist_y"]) + WAIST_EASE
        assert waists == pytest.approx(girth, rel=2e-3), (shape, seed)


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
        hip_v = design["waist_y"] - measure.hip_y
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
        assert sewn.stitched == side
        assert signed_distance(making_body.vertices, making_body.faces, sewn.vertices).min() > MIN_GAP - 0.003
        waist = waist_loop(sewn.vertices, sewn.faces)
        assert np.allclose(sewn.vertices[waist, 1], pattern.design["waist_y"], atol=1e-9)
        assert sewn.pattern.shape == (len(sewn.faces), 3, 2) and sewn.panels.max() == 1
        if shape == "a_line":
            assert stretch_summary(sewn.vertices, sewn.faces, sewn.pattern)["p95"] < 1.15


def test_garments_synth_draws_designed_skirts_and_drapes_them(tmp_path):
    """``garments synth --patterns designed``: a library of designed skirts, each drawn, sewn,
    draped and checked with the cloth limits, written with its readable pattern; its hem hangs
    where the program put it; a second run resumes (nothing made again)."""
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.cloth import ClothConfig
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.pattern import stretch_summary

    cloth = ClothConfig(edge=0.03, drape=DrapeSettings(max_seconds=3.0), patterns="designed")
    lines = []
    folders = synth_library(tmp_path / "lib", 0, count=2, cloth=cloth, variants=[("skirt", None)], log=lines.append)
    assert len(folders) == 2
    for folder in folders:
        garment = load_garment(folder)
        params, cloth_report = garment.meta["parameters"], garment.meta["cloth"]
        assert params["pattern"] == "designed" and params["shape"] in ("straight", "a_line", "circle")
        sewing = json.loads((folder / "pattern.json").read_text())
        assert set(sewing["panels"]) == {"front", "back"} and len(sewing["stitches"]) == 2
        assert sewing["stitches"][0] == [{"panel": "front", "edge": "right"}, {"panel": "back", "edge": "left"}]
        assert [edge["name"] for edge in sewing["panels"]["front"]["edges"]] == ["hem", "right", "waist", "left"]
        stretch = stretch_summary(garment.vertices, garment.faces, garment.pattern)
        assert stretch["p95"] <= 1.10 and stretch["max"] <= 2.0 and cloth_report["panels"] == 2
        assert cloth_report["penetration_before_set_off_m"] <= 0.004
        hem = garment.vertices[:, 1].min()
        assert abs(hem - sewing["design"]["hem_y"]) < 0.06, (params["shape"], hem, sewing["design"]["hem_y"])
    again = []
    synth_library(tmp_path / "lib", 0, count=2, cloth=cloth, variants=[("skirt", None)], log=again.append)
    assert sum("done already" in line for line in again) == 2
