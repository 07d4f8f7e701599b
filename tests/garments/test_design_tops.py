"""Issue 40: tops (shirts) drawn by a pattern program from the body's measurements: four half
bodices and two sleeves, sewn round the T-pose body and draped; and dresses, such a bodice sewn
to a skirt at the waist (lgnprep/garments/design_top.py)."""

import json

import numpy as np
import pytest

from lgnprep.errors import LgnprepError

SPACING = 0.02
VARIANTS = (("none", 0), ("short", 1), ("long", 2), ("long", 3))


@pytest.fixture(scope="module")
def measure(making_body):
    from lgnprep.garments.design import Measurements

    return Measurements(making_body)


def _pattern(measure, variant, seed, spacing=SPACING, **override):
    from lgnprep.garments.design import PROGRAMS
    from lgnprep.garments.design_top import sample_top

    return PROGRAMS["shirt"][1](measure, {**sample_top(np.random.default_rng(seed), variant), **override}, spacing)


def test_the_tops_measurements_are_the_bodys(measure, making_body):
    """The arm's root lies inside the shoulder joint; armpit, top of the root and neck in the
    body's order; a row's two halves (front and back) together are half its hull's perimeter
    (scipy's hull of trimesh's section, clipped by hand where the arms are); the arm is thinner at
    the wrist than at the upper arm."""
    import trimesh
    from scipy.spatial import ConvexHull

    top = measure.top
    assert 0.0 < top.x_cut < top.shoulder[0]
    assert top.pit_y < top.root_top_y < top.neck_y
    mesh = trimesh.Trimesh(making_body.vertices, making_body.faces, process=False)
    for y in (0.2, 0.0, 0.5 * (top.pit_y + top.root_top_y)):
        section = mesh.section(plane_origin=[0.0, y, 0.0], plane_normal=[0.0, 1.0, 0.0])
        points, opening = np.asarray(section.vertices)[:, [0, 2]], 0.0
        if y > top.pit_y:  # clipped at the arm's root: the opening there is the sleeve's, not the bodice's
            cut = []
            for polyline in section.discrete:
                p = np.asarray(polyline)[:, [0, 2]]
                for a, b in zip(p[:-1], p[1:]):
                    if (a[0] - top.x_cut) * (b[0] - top.x_cut) < 0:
                        cut.append(a + (top.x_cut - a[0]) / (b[0] - a[0]) * (b - a))
            cut = np.array(cut)
            opening = np.ptp(cut[:, 1])
            points = np.vstack([points[np.abs(points[:, 0]) <= top.x_cut], cut, cut * [-1.0, 1.0]])
        perimeter = ConvexHull(points).area  # 2-D: area is the perimeter
        front, back = top.half_lengths(y)
        assert front + back == pytest.approx(perimeter / 2.0 - opening, rel=0.02), y
        assert front > 0.05 and back > 0.05
    upper, lower = top.arm_length()
    assert top.arm_girth(0.1) > top.arm_girth(upper + 0.9 * lower) > 0.08


def test_a_tops_panels_fit_the_body_and_its_stitches_match(measure):
    """Every stitch's two edges equal and sampled alike; a sleeve's cap as long as its two
    armholes; the panels counter-clockwise; every bodice row below the armpit (four quarters)
    holds the body's girth; a loose bodice's side seam is straight, a fitted one's comes in at the
    waist; every sleeve row past its root holds the arm's girth and ARM_EASE; a long sleeve runs
    the arm's length to within 3 cm of the wrist."""
    from lgnprep.garments.design import check_stitches
    from lgnprep.garments.design_top import ARM_EASE, CAP_BLEND, sample_top

    top = measure.top
    fits = set()
    for variant, seed in VARIANTS:
        pattern = _pattern(measure, variant, seed)
        design = pattern.design
        check_stitches(pattern)
        names = [panel.name for panel in pattern.panels]
        assert names[:4] == ["front_left", "back_left", "front_right", "back_right"]
        cuffs = 2 if design.get("cuff_height") else 0  # a long sleeve's cuff: a panel and two stitches more
        assert cuffs == 0 or variant == "long"
        assert len(names) == (4 if variant == "none" else 6) + cuffs
        assert len(pattern.stitches) == (6 if variant == "none" else 12) + 2 * cuffs
        for panel in pattern.panels:
            outline = panel.outline
            area = 0.5 * np.sum(outline[:, 0] * np.roll(outline[:, 1], -1) - np.roll(outline[:, 0], -1) * outline[:, 1])
            assert area > 0, (panel.name, "counter-clockwise")
        side = np.array(design["side"])  # (x, -v) from the armpit down
        for v in np.linspace(-side[0, 1] + 0.01, -side[-1, 1] - 0.01, 8):
            x = np.interp(-v, side[::-1, 1], side[::-1, 0])
            assert 4.0 * x >= top.girth(design["neck_y"] - v), (variant, v)
        fits.add(design["fit"])
        if design["fit"] == "loose":
            assert np.ptp(side[:, 0]) < 1e-12
        else:
            assert side[1, 0] < min(side[0, 0], side[-1, 0])
        if variant != "none":
            sleeve = pattern.panel("sleeve_left")
            cap = sleeve.edge("cap_front").length + sleeve.edge("cap_back").length
            holes = pattern.panel("front_left").edge("armhole").length + pattern.panel("back_left").edge("armhole").length
            assert cap == pytest.approx(holes, rel=1e-9)
            for s in np.linspace(1.5 * CAP_BLEND, design["sleeve_length"], 6):
                left = np.interp(-s, *_by_y(sleeve.edge("underarm_front").points))
                right = np.interp(-s, *_by_y(sleeve.edge("underarm_back").points))
                assert right - left >= top.arm_girth(s) + ARM_EASE - 1e-6, (variant, s)
            if variant == "long":
                upper, lower = top.arm_length()
                assert upper + lower - 0.03 <= design["sleeve_length"] <= upper + lower
                if cuffs:  # the sleeve ends a cuff's height short, its end as long as the cuff round
                    assert design["sleeve_panel_length"] == pytest.approx(design["sleeve_length"] - design["cuff_height"])
                    band = pattern.panel("cuff_left")
                    assert band.edge("sleeve").length == pytest.approx(sleeve.edge("cuff").length, abs=1e-9)
                    assert band.edge("underarm_front").length == pytest.approx(design["cuff_height"])
    assert fits == {"fitted", "loose"} or len(VARIANTS) < 2
    assert _pattern(measure, "long", 2).design["cuff_height"] > 0.0  # VARIANTS holds a cuff
    assert {sample_top(np.random.default_rng(0), "short", stratum=(k, 2))["fit"] for k in range(2)} == {"fitted", "loose"}
    with pytest.raises(LgnprepError, match="shirt variant 'cropped'"):
        sample_top(np.random.default_rng(0), "cropped")


def _by_y(points):
    order = np.argsort(points[:, 1])
    return points[order, 1], points[order, 0]


def test_a_straps_armhole_falls_from_the_shoulder_without_a_lip(measure):
    """A sleeveless top's strap: at least two faces and 4 cm wide at the library's edge, its
    armhole going down from the shoulder point, not out along the shoulder's slope (which ran
    3.5 cm out in the first 4 mm and stood up in a point, its faces stretched past 2x)."""
    from lgnprep.garments.design_top import STRAP_INSET

    for seed in range(4):
        for inset in STRAP_INSET:
            pattern = _pattern(measure, "none", seed, 0.03, armhole_inset=inset)
            for name in ("front_left", "back_left"):
                panel = pattern.panel(name)
                strap = panel.edge("shoulder")
                assert len(strap.points) - 1 >= 2 and strap.length >= 0.04, (seed, inset, name, strap.length)
                hole = np.abs(panel.edge("armhole").points)  # x away from the centre line (a back is mirrored)
                hole[:, 1] *= -1.0  # y: up
                top, low = hole[np.argmax(hole[:, 1])], hole[np.argmin(hole[:, 1])]  # the shoulder point, the underarm
                near = hole[hole[:, 1] >= top[1] - 0.03]  # its top 3 cm
                assert near[:, 0].max() - top[0] <= 0.01, (seed, inset, name, near[:, 0].max() - top[0])
                assert low[0] > top[0] + 0.01  # the underarm lies out at the side seam: the armhole widens below


def test_a_top_is_sewn_round_the_body(measure, making_body):
    """Sewn: one piece with the hem, the neck and two cuffs (or armholes) open, every stitch welded
    where it was placed (to a micrometre), nothing inside the body, each cuff round its own arm;
    its flat panels' rims turn by more than 30 degrees only at their corners (six a bodice, and a
    fitted side seam's waist; four a sleeve)."""
    from lgnprep.garments.design import sew
    from lgnprep.garments.pattern import flat_rim_turning_deg
    from lgnprep.garments.repair import boundary_loops
    from lgnprep.geometry import signed_distance
    from tests.garments.test_design_pants import assert_one_piece

    for variant, seed in VARIANTS[:3]:
        pattern = _pattern(measure, variant, seed)
        sewn = sew(pattern, measure, SPACING, "shirt")
        cuffs = 2 if pattern.design.get("cuff_height") else 0
        assert_one_piece(sewn, openings=4, panels=(4 if variant == "none" else 6) + cuffs, gap=1e-6)
        assert signed_distance(making_body.vertices, making_body.faces, sewn.vertices).min() > 0.0
        loops = [np.unique(half) for half, _ in boundary_loops(sewn.vertices, sewn.faces)]
        hem = min(loops, key=lambda loop: sewn.vertices[loop, 1].mean())
        assert np.allclose(sewn.vertices[hem, 1], pattern.design["hem_y"], atol=1e-6)
        arms = sorted(loops, key=lambda loop: -np.abs(sewn.vertices[loop, 0]).mean())[:2]
        assert sorted(np.sign(sewn.vertices[loop, 0]).mean() for loop in arms) == [-1.0, 1.0]
        corners = 4 * 7 + (0 if variant == "none" else 2 * 4) + 4 * cuffs
        turning = flat_rim_turning_deg(sewn.pattern)
        assert (turning > 30.0).sum() <= corners and np.median(turning) < 10.0


@pytest.mark.parametrize("phenotype", [{"gender": 0.0, "weight": 0.7, "height": 0.3},
                                       {"gender": 1.0, "weight": 0.3, "height": 0.7, "muscle": 0.7},
                                       {"age": 0.7, "proportions": 0.35, "weight": 0.6}])
def test_long_sleeves_reach_the_wrist_on_other_bodies(phenotype):
    """Over other phenotypes, a long sleeve's cuffs (at both ends of its range) lie within 3 cm of
    the wrist joints, sewn clear of the body; a sleeveless top sews too."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.design import Measurements, sew
    from lgnprep.garments.design_top import SLEEVE_LENGTHS
    from lgnprep.garments.repair import boundary_loops
    from lgnprep.garments.synth import MAKING_POSE, Landmarks
    from lgnprep.geometry import signed_distance

    body = make_body(phenotype, pose=MAKING_POSE)
    measure = Measurements(body)
    wrists = Landmarks.from_body(body).wrist
    for fraction, cuff in zip(SLEEVE_LENGTHS["long"], (0.0, 0.07)):  # the longer one with a cuff
        sewn = sew(_pattern(measure, "long", 7, 0.03, sleeve_fraction=fraction, cuff_height=cuff), measure, 0.03,
                   "shirt")
        loops = [np.unique(half) for half, _ in boundary_loops(sewn.vertices, sewn.faces)]
        cuffs = sorted(loops, key=lambda loop: -np.abs(sewn.vertices[loop, 0]).mean())[:2]
        for cuff in cuffs:
            centre = sewn.vertices[cuff].mean(axis=0)
            assert np.linalg.norm(wrists - centre, axis=1).min() <= 0.03, (fraction, centre)
        assert signed_distance(body.vertices, body.faces, sewn.vertices).min() > 0.0
    sew(_pattern(measure, "none", 7, 0.03), measure, 0.03, "shirt")


def test_garments_synth_draws_designed_tops_and_drapes_them(tmp_path, making_body):
    """``garments synth --patterns designed``: a library's sleeveless, short- and long-sleeved tops,
    fitted and loose, each drawn, sewn, draped and checked with the cloth limits, written with its
    readable pattern; every stitch found again on the written garment (the sleeves' underarm seams
    too), its two flat edges equal; the drape moved the cloth, and a drape that hands back the
    sewn panels is refused."""
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.cloth import ClothConfig
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.pattern import stretch_summary
    from lgnprep.garments.show import stitches
    from tests.garments.test_design_pants import assert_the_drape_moved_it_and_a_no_op_is_refused

    cloth = ClothConfig(edge=0.03, drape=DrapeSettings(max_seconds=3.0), patterns="designed")
    variants = [("shirt", "none"), ("shirt", "short"), ("shirt", "long")]
    folders = synth_library(tmp_path / "lib", 0, count=2, cloth=cloth, variants=variants, log=[].append)
    assert len(folders) == 6
    assert {load_garment(folder).meta["parameters"]["fit"] for folder in folders} == {"fitted", "loose"}
    for folder in folders:
        garment = load_garment(folder)
        report = garment.meta["cloth"]
        sewing = json.loads((folder / "pattern.json").read_text())
        sleeved = garment.meta["parameters"]["variant"] != "none"
        cuffs = 2 if sewing["design"].get("cuff_height") else 0
        assert len(sewing["panels"]) == (6 if sleeved else 4) + cuffs and report["panels"] == len(sewing["panels"])
        stretch = stretch_summary(garment.vertices, garment.faces, garment.pattern)
        assert 0.97 <= stretch["median"] <= 1.04 and stretch["p95"] <= 1.10 and stretch["max"] <= 2.0
        assert report["penetration_before_set_off_m"] <= 0.004
        runs = stitches(garment.faces, garment.pattern)
        assert len(runs) == len(sewing["stitches"]) == (12 if sleeved else 6) + 2 * cuffs
        for run in runs:
            one, other = (np.linalg.norm(run[:, k, 1] - run[:, k, 0], axis=1).sum() for k in (0, 1))
            assert abs(one - other) <= 0.005 * one
    assert_the_drape_moved_it_and_a_no_op_is_refused(folders[-1], making_body, cloth, 0.002)


def test_a_dress_is_a_bodice_sewn_to_a_skirt(measure, making_body):
    """A dress: a top's bodice ending at the waist seam and a skirt's two panels (the three shapes
    in turn), each skirt panel's waist in two halves as long as the bodice halves' hems (to the
    micrometre, sampled alike) and sewn to them; sewn, one piece with the hem, the neck and two
    cuffs or armholes open, the waist seam's two sides (placed by two programs) met within 4 cm,
    the hem within 2 cm of the skirt's (a placed row that moves out falls by less; a circle skirt
    starts as a disc), clear of the body."""
    from lgnprep.garments.design import PROGRAMS, SKIRT_SHAPES, check_stitches, sew
    from lgnprep.garments.design_top import sample_dress
    from lgnprep.geometry import signed_distance
    from tests.garments.test_design_pants import assert_one_piece

    shapes = set()
    for k, variant in enumerate(("none", "short", "long")):
        params = sample_dress(np.random.default_rng(k), variant, stratum=(k, 3))
        pattern = PROGRAMS["dress"][1](measure, params, 0.03)
        check_stitches(pattern)
        shapes.add(pattern.design["skirt"]["shape"])
        bodice = (4 if variant == "none" else 6) + (2 if pattern.design.get("cuff_height") else 0)
        assert len(pattern.panels) == bodice + 2
        assert len(pattern.stitches) == (6 if variant == "none" else 12) + 6 + (2 if pattern.design.get("cuff_height") else 0) * 2
        for half, waist in (("front_left", "waist_right"), ("front_right", "waist_left"), ("back_left", "waist_left"),
                            ("back_right", "waist_right")):
            side = "skirt_front" if half.startswith("front") else "skirt_back"
            assert pattern.panel(half).edge("hem").length == pytest.approx(pattern.panel(side).edge(waist).length, abs=1e-9)
        sewn = sew(pattern, measure, 0.03, "dress")
        assert_one_piece(sewn, openings=4, panels=bodice + 2, gap=0.04)
        if pattern.design["skirt"]["shape"] != "circle":  # a circle starts as a disc at the waist, and falls
            assert sewn.vertices[:, 1].min() == pytest.approx(pattern.design["skirt"]["hem_y"], abs=0.02)
        assert signed_distance(making_body.vertices, making_body.faces, sewn.vertices).min() > 0.0
    assert shapes == set(SKIRT_SHAPES)


def test_garments_synth_draws_designed_dresses_and_drapes_them(tmp_path):
    """``garments synth --patterns designed``: a library's three dresses, one of each skirt shape
    (a circle's batch allowed its longer settle), drawn, sewn, draped and checked with the cloth
    limits, every stitch found again on the written garment with its two flat edges equal."""
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.cloth import ClothConfig
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.pattern import stretch_summary
    from lgnprep.garments.show import stitches

    cloth = ClothConfig(edge=0.03, drape=DrapeSettings(max_seconds=3.0), patterns="designed")
    folders = synth_library(tmp_path / "lib", 0, count=3, cloth=cloth, variants=[("dress", "none")], log=[].append)
    assert len(folders) == 3
    assert {load_garment(f).meta["parameters"]["skirt"]["shape"] for f in folders} == {"straight", "a_line", "circle"}
    for folder in folders:
        garment = load_garment(folder)
        sewing = json.loads((folder / "pattern.json").read_text())
        assert len(sewing["panels"]) == 6 and len(sewing["stitches"]) == 12
        stretch = stretch_summary(garment.vertices, garment.faces, garment.pattern)
        assert 0.97 <= stretch["median"] <= 1.04 and stretch["p95"] <= 1.10 and stretch["max"] <= 2.0
        assert garment.meta["cloth"]["penetration_before_set_off_m"] <= 0.004
        runs = stitches(garment.faces, garment.pattern)
        assert len(runs) == 12
        for run in runs:
            one, other = (np.linalg.norm(run[:, k, 1] - run[:, k, 0], axis=1).sum() for k in (0, 1))
            assert abs(one - other) <= 0.005 * one


def test_a_coat_is_a_top_open_at_the_front(measure, making_body):
    """A coat: a top's panels with its fronts not sewn at the centre, their edges ``front_slit``
    short of it (its opening), its hem by the knee and more ease; sewn, one piece with two openings
    besides the cuffs or armholes merged into one (hem, front and neck), clear of the body; the
    front edges lie the slit either side of the body's middle."""
    from lgnprep.garments.design import PROGRAMS, check_stitches, sew
    from lgnprep.garments.design_top import COAT_SLIT, sample_coat
    from lgnprep.geometry import signed_distance
    from tests.garments.test_design_pants import assert_one_piece

    for k, variant in enumerate(("none", "long")):
        params = sample_coat(np.random.default_rng(k), variant, stratum=(k, 2))
        assert COAT_SLIT[0] <= params["front_slit"] <= COAT_SLIT[1]
        pattern = PROGRAMS["coat"][1](measure, params, 0.03)
        check_stitches(pattern)
        assert (("front_left", "centre"), ("front_right", "centre")) not in pattern.stitches
        assert pattern.design["hem_y"] == pytest.approx(measure.knee_y + params["hem_above_knee"])
        sewn = sew(pattern, measure, 0.03, "coat")
        assert_one_piece(sewn, openings=3, panels=(4 if variant == "none" else 6) + (2 if pattern.design.get("cuff_height")
                                                                                     else 0), gap=1e-6)
        assert signed_distance(making_body.vertices, making_body.faces, sewn.vertices).min() > 0.0
        front = pattern.panel("front_left").edge("centre").points
        assert np.allclose(front[:, 0], params["front_slit"])


def test_garments_synth_draws_designed_coats_and_drapes_them(tmp_path):
    """``garments synth --patterns designed``: a library's two long-sleeved coats, fitted and
    loose, drawn, sewn, draped and checked with the cloth limits, open at the front (no stitch
    there: 11, or 15 with cuffs, found again on the written garment, each's two flat edges equal)."""
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.cloth import ClothConfig
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.pattern import stretch_summary
    from lgnprep.garments.show import stitches

    cloth = ClothConfig(edge=0.03, drape=DrapeSettings(max_seconds=3.0), patterns="designed")
    folders = synth_library(tmp_path / "lib", 0, count=2, cloth=cloth, variants=[("coat", "long")], log=[].append)
    assert {load_garment(f).meta["parameters"]["fit"] for f in folders} == {"fitted", "loose"}
    for folder in folders:
        garment = load_garment(folder)
        stretch = stretch_summary(garment.vertices, garment.faces, garment.pattern)
        assert 0.97 <= stretch["median"] <= 1.04 and stretch["p95"] <= 1.10 and stretch["max"] <= 2.0
        assert garment.meta["cloth"]["penetration_before_set_off_m"] <= 0.004
        runs = stitches(garment.faces, garment.pattern)
        sewing = json.loads((folder / "pattern.json").read_text())
        assert len(runs) == len(sewing["stitches"]) == 11 + (4 if sewing["design"]["cuff_height"] else 0)  # cuffs: 4 more
        for run in runs:
            one, other = (np.linalg.norm(run[:, k, 1] - run[:, k, 0], axis=1).sum() for k in (0, 1))
            assert abs(one - other) <= 0.005 * one
