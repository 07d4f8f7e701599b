"""Issue 40: pants drawn by a pattern program from the body's measurements (four panels: a front
and a back for each leg), sewn round the body and draped (lgnprep/garments/design.py)."""

import json

import numpy as np
import pytest

from lgnprep.errors import LgnprepError

SPACING = 0.02
VARIANTS = (("long", 0), ("short", 1), ("long", 2))


@pytest.fixture(scope="module")
def measure(making_body):
    from lgnprep.garments.design import Measurements

    return Measurements(making_body)


def _pattern(measure, variant, seed, spacing=SPACING, **override):
    from lgnprep.garments.design import pant_pattern, sample_pant

    return pant_pattern(measure, {**sample_pant(np.random.default_rng(seed), variant), **override}, spacing)


def _front_layout(panel):
    """A panel's outline in the left leg's front layout (the side seam towards +x)."""
    return panel.outline * [-1.0 if panel.rows["mirror"] else 1.0, 1.0]


def _crossings(panel, v):
    """x (front layout) where the horizontal line y = -v crosses the panel's outline: two."""
    outline = _front_layout(panel)
    closed = np.vstack([outline, outline[:1]])
    crossings = []
    for a, b in zip(closed[:-1], closed[1:]):
        if (a[1] + v) * (b[1] + v) < 0:
            crossings.append(a[0] + (-v - a[1]) / (b[1] - a[1]) * (b[0] - a[0]))
    assert len(crossings) == 2, (panel.name, v)
    return sorted(crossings)


def _width(panel, v):
    """The panel's row at depth ``v`` below its waist: its length across (m)."""
    inner, side = _crossings(panel, v)
    return side - inner


def test_a_pants_panels_hold_the_body_and_its_stitches_match(measure):
    """Four panels, counter-clockwise, evenly sampled; every stitch's two edges equal and sampled
    alike; the four waists make the waist's girth and ease; the side seam follows the body's
    girth down to the seat (four times its distance from the centre line within 1 cm of the
    girth and its ease); every row of a leg, its
    front and back together, holds the leg's girth and LEG_EASE; the crotch seam, front and back,
    is as long as the body's middle from waist to waist."""
    from lgnprep.garments.design import LEG_EASE, WAIST_EASE, _polyline_length, check_stitches

    for variant, seed in VARIANTS:
        pattern = _pattern(measure, variant, seed)
        design = pattern.design
        check_stitches(pattern)
        names = ["front_left", "back_left", "front_right", "back_right"]
        banded = design.get("band_height", 0.0) > 0.0  # a waistband: a band over each panel, 8 stitches more
        assert [panel.name for panel in pattern.panels] == names + ([f"band_{n}" for n in names] if banded else [])
        assert len(pattern.stitches) == 6 + (8 if banded else 0)
        for panel in pattern.panels:
            outline = panel.outline
            area = 0.5 * np.sum(outline[:, 0] * np.roll(outline[:, 1], -1) - np.roll(outline[:, 0], -1) * outline[:, 1])
            assert area > 0, "counter-clockwise"
            assert [edge.name for edge in panel.edges][0] == "hem"
            for edge in panel.edges:
                steps = np.linalg.norm(np.diff(edge.points, axis=0), axis=1)
                assert 0.6 * SPACING < steps.mean() < 1.5 * SPACING or len(steps) == 1
        top = [panel for panel in pattern.panels if panel.name.startswith("band_")] or pattern.panels
        waists = sum(panel.edge("waist").length for panel in top)  # the top's (a waistband's, where there is one)
        assert waists == pytest.approx(measure.girth(design["waist_y"]) + WAIST_EASE, rel=2e-3)
        if banded:  # its bottom the pant's waist, its height the band's
            for name in names:
                assert pattern.panel(f"band_{name}").edge("hem").length == pytest.approx(
                    pattern.panel(name).edge("waist").length, abs=1e-12)
            assert design["waist_y"] - design["pant_waist_y"] == pytest.approx(design["band_height"])
        waist_y = design.get("pant_waist_y", design["waist_y"])  # the pant's own waist
        front, back = pattern.panel("front_left"), pattern.panel("back_left")
        for v in np.linspace(0.2, 0.9, 5) * (waist_y - design["seat_y"]):
            ease = WAIST_EASE + (design["hip_ease"] - WAIST_EASE) * v / (waist_y - design["seat_y"])
            side = _crossings(front, v)[1]  # the side seam, from the centre line
            assert 4 * side == pytest.approx(measure.girth(waist_y - v) + ease, abs=0.01)
        for v in np.linspace(design["rise"] + 0.01, design["length"] - 0.01, 12):
            y = waist_y - v
            assert _width(front, v) + _width(back, v) >= measure.leg_girth(y) + LEG_EASE - 1e-6, (variant, v)
        crotch = front.edge("crotch").length + back.edge("crotch").length
        paths = measure.rise_paths(waist_y, 0.008)
        assert crotch >= sum(_polyline_length(path) for path in paths) - 1e-6
        # the back's crotch reaches further than the front's (round the seat)
        assert back.rows["extension"] > front.rows["extension"] > 0


def assert_one_piece(sewn, openings, panels, gap):
    """A sewn garment is one manifold piece with ``openings`` boundary loops, its flat pattern
    ``panels`` panels, its stitches' points placed within ``gap`` of each other."""
    from lgnprep.geometry import mesh_topology

    topology = mesh_topology(sewn.faces, len(sewn.vertices))
    assert (topology.components, topology.boundary_loops, topology.non_manifold_edges) == (1, openings, 0)
    assert sewn.widest_gap < gap
    assert sewn.panels.max() + 1 == panels and sewn.pattern.shape == (len(sewn.faces), 3, 2)


def test_a_pant_is_sewn_round_the_body_into_trousers(measure, making_body):
    """Sewn: one piece with three openings (the waist and two hems), every stitch welded point for
    point where it was placed, the waist at the design's height, each hem round its own leg at
    the design's height, nothing inside the body; its flat panels laid out as four, rims smooth
    (only the panels' 5 corners each turn by more than 30 degrees)."""
    from lgnprep.garments.cloth import waist_loop
    from lgnprep.garments.design import sew
    from lgnprep.garments.pattern import flat_rim_turning_deg
    from lgnprep.garments.repair import boundary_loops
    from lgnprep.geometry import signed_distance

    for variant, seed in VARIANTS[:2]:
        pattern = _pattern(measure, variant, seed)
        sewn = sew(pattern, measure, SPACING, "pant")
        bands = 4 if pattern.design.get("band_height") else 0
        assert_one_piece(sewn, openings=3, panels=4 + bands, gap=1e-9)
        waist = waist_loop(sewn.vertices, sewn.faces)
        assert np.allclose(sewn.vertices[waist, 1], pattern.design["waist_y"], atol=1e-6)
        hems = sorted((np.unique(half) for half, _ in boundary_loops(sewn.vertices, sewn.faces)),
                      key=lambda loop: sewn.vertices[loop, 1].mean())[:2]
        for loop in hems:
            assert np.allclose(sewn.vertices[loop, 1], pattern.design["hem_y"], atol=1e-6)
        sides = sorted(np.sign(sewn.vertices[loop, 0]).mean() for loop in hems)
        assert sides == [-1.0, 1.0]  # each hem wholly round one leg
        assert signed_distance(making_body.vertices, making_body.faces, sewn.vertices).min() > 0.0
        assert (flat_rim_turning_deg(sewn.pattern) > 30.0).sum() == 20 + 4 * bands  # a band's 4 corners
    assert any(_pattern(measure, v, s).design["band_height"] for v, s in VARIANTS[:2])  # one with a waistband


@pytest.mark.parametrize("phenotype", [{"gender": 0.0, "weight": 0.7, "height": 0.3},
                                       {"gender": 1.0, "weight": 0.3, "height": 0.7, "muscle": 0.7},
                                       {"age": 0.7, "proportions": 0.35, "weight": 0.6}])
def test_long_pants_reach_the_ankle_and_sit_at_the_waist_on_other_bodies(phenotype):
    """Over other phenotypes, a long pant's hems (at both ends of its range) end within 3 cm of
    the ankle (the foot joint's height), a short pant's below the crotch, the waist within 3 cm of
    the natural waist (spine03), sewn clear of the body."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.cloth import waist_loop
    from lgnprep.garments.design import PANT_LENGTHS, Measurements, sew
    from lgnprep.garments.synth import MAKING_POSE, WAIST_ABOVE, Landmarks
    from lgnprep.geometry import signed_distance

    body = make_body(phenotype, pose=MAKING_POSE)
    measure = Measurements(body)
    marks = Landmarks.from_body(body)
    ankle = float(marks.ankle[:, 1].mean())
    for fraction, waist_above in zip(PANT_LENGTHS["long"], WAIST_ABOVE):
        pattern = _pattern(measure, "long", 5, 0.03, leg_fraction=fraction, waist_above=waist_above)
        sewn = sew(pattern, measure, 0.03, "pant")
        assert abs(sewn.vertices[:, 1].min() - ankle) <= 0.03, (fraction, sewn.vertices[:, 1].min() - ankle)
        waist = sewn.vertices[waist_loop(sewn.vertices, sewn.faces), 1]
        assert np.abs(waist - marks.waist_y).max() <= 0.03 + 1e-9  # WAIST_ABOVE's ends: 3 cm, to rounding
        assert signed_distance(body.vertices, body.faces, sewn.vertices).min() > 0.0
    short = sew(_pattern(measure, "short", 5, 0.03, leg_fraction=PANT_LENGTHS["short"][0]), measure, 0.03, "pant")
    assert short.vertices[:, 1].min() < measure.crotch_point[1] - 0.05


def test_garments_synth_draws_designed_pants_and_drapes_them(tmp_path, making_body):
    """``garments synth --patterns designed``: a library's three long pants, one of each fit, each
    drawn, sewn, draped and checked with the cloth limits, written with its readable pattern; the
    hems hang within 3 cm of the ankle; the six stitches are found again on the written garment,
    each's two flat edges equal in length; the drape moved the cloth, and a drape that hands
    back the sewn panels is refused; a second run resumes."""
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.cloth import ClothConfig
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.pattern import stretch_summary
    from lgnprep.garments.show import library_sheet, stitch_names, stitches
    from lgnprep.garments.synth import Landmarks

    cloth = ClothConfig(edge=0.03, drape=DrapeSettings(max_seconds=3.0), patterns="designed")
    folders = synth_library(tmp_path / "lib", 0, count=3, cloth=cloth, variants=[("pant", "long")], log=[].append)
    assert len(folders) == 3
    assert {load_garment(folder).meta["parameters"]["fit"] for folder in folders} == {"slim", "straight", "wide"}
    ankle = float(Landmarks.from_body(making_body).ankle[:, 1].mean())
    for folder in folders:
        garment = load_garment(folder)
        report = garment.meta["cloth"]
        sewing = json.loads((folder / "pattern.json").read_text())
        names = {"front_left", "back_left", "front_right", "back_right"}
        banded = sewing["design"].get("band_height", 0.0) > 0.0
        assert set(sewing["panels"]) == names | ({f"band_{n}" for n in names} if banded else set())
        assert len(sewing["stitches"]) == (14 if banded else 6) and report["panels"] == len(sewing["panels"])
        stretch = stretch_summary(garment.vertices, garment.faces, garment.pattern)
        assert 0.97 <= stretch["median"] <= 1.04 and stretch["p95"] <= 1.10 and stretch["max"] <= 2.0
        assert report["penetration_before_set_off_m"] <= 0.004
        assert abs(garment.vertices[:, 1].min() - ankle) <= 0.03
        runs = stitches(garment.faces, garment.pattern)
        assert len(runs) == len(sewing["stitches"])
        for run in runs:
            one, other = (np.linalg.norm(run[:, k, 1] - run[:, k, 0], axis=1).sum() for k in (0, 1))
            assert abs(one - other) <= 0.005 * one and one > (0.02 if banded else 0.2)
        assert "side: front_left = back_left" not in stitch_names(folder)  # the file's names, as written
        assert stitch_names(folder)[0] == "front_left.side = back_left.side"
    assert library_sheet(tmp_path / "lib", tmp_path / "sheet.png") == 3
    again = []
    synth_library(tmp_path / "lib", 0, count=3, cloth=cloth, variants=[("pant", "long")], log=again.append)
    assert sum("done already" in line for line in again) == 3
    assert_the_drape_moved_it_and_a_no_op_is_refused(folders[0], making_body, cloth, 0.005)


def assert_the_drape_moved_it_and_a_no_op_is_refused(folder, body, cloth, moved):
    """The written garment of ``folder`` lies a median ``moved`` m or more from where its panels
    were sewn round ``body`` (made again from its parameters, face for face); a drape that hands
    the sewn panels back, claiming to have settled, is refused."""
    from lgnprep.garments.cloth import finish_cloth
    from lgnprep.garments.design import Measurements, designed_cut
    from lgnprep.garments.engine import at_rest
    from lgnprep.garments.library import load_garment

    garment = load_garment(folder)
    category = garment.category
    cut = designed_cut(body, Measurements(body), category, garment.meta["parameters"], cloth.edge, category)
    assert np.array_equal(cut.faces, garment.faces)
    assert np.median(np.linalg.norm(garment.vertices - cut.vertices, axis=1)) > moved
    settled = {"settled_fraction": 1.0, "simulated_seconds": 1.0, "settings": cloth.drape.as_dict(), "seam_edges": 1}
    rest = at_rest(cut.scene(cut.vertices, body), cloth.drape)
    with pytest.raises(LgnprepError, match=rf"{category}: rejected after draping"):
        finish_cloth(cut, cut.vertices.copy(), settled, rest, body, cloth, category)
