import hashlib

import igl

import numpy as np
import pytest
import trimesh

from lgnprep.categories import EXPECTED_LOOPS, VARIANTS
from lgnprep.geometry.triangles import self_intersecting_faces
from lgnprep.geometry import mesh_topology, signed_distance


@pytest.mark.parametrize("category, variant", VARIANTS, ids=[f"{c}-{v}" for c, v in VARIANTS])
def test_synthesized_garment_is_a_clean_open_garment(synthesized, making_body, category, variant):
    params, vertices, faces = synthesized[category, variant]
    t = mesh_topology(faces, len(vertices))
    assert t.boundary_loops == EXPECTED_LOOPS[category]
    assert t.is_edge_manifold and t.components == 1 and not t.is_closed
    assert self_intersecting_faces(vertices, faces) == 0
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    assert mesh.area_faces.min() > 1e-9  # no degenerate face (m^2)
    edges = mesh.edges_unique_length
    assert 0.003 < np.median(edges) < 0.02 and np.percentile(edges, 99) < 0.03
    clearance = signed_distance(making_body.vertices, making_body.faces, vertices)
    assert clearance.min() > 0.3 * params["looseness"], clearance.min()


@pytest.mark.parametrize("category, variant", VARIANTS, ids=[f"{c}-{v}" for c, v in VARIANTS])
def test_looseness_is_drawn_from_its_range_and_measured_on_the_cloth(synthesized, making_body, category, variant):
    from lgnprep.garments.synth import LOOSENESS

    params, vertices, _ = synthesized[category, variant]
    low, high = LOOSENESS[category]
    assert low <= params["looseness"] <= high or params["looseness"] == 0.5 * 0.015  # half a test cell
    gap = signed_distance(making_body.vertices, making_body.faces, vertices)
    wrinkles = params["wrinkle_amplitude"] * params["looseness"]
    if category in ("shirt", "pant"):  # an offset surface: the cloth lies at the looseness, +- the wrinkles
        assert abs(np.median(gap) - params["looseness"]) < wrinkles + 0.006, (np.median(gap), params["looseness"])
    else:  # skirts, dresses and coats flare away from the legs: looser still
        assert np.median(gap) > params["looseness"] - wrinkles


def test_pant_waist_covers_any_shirt_hem(synthesized):
    """Every shirt's hem lies inside every pant's waist: a tucked shirt is covered there."""
    pants = [v for (c, _), (_, v, _) in synthesized.items() if c == "pant"]
    shirts = [v for (c, _), (_, v, _) in synthesized.items() if c == "shirt"]
    assert min(v[:, 1].max() for v in pants) > max(v[:, 1].min() for v in shirts) + 0.02


def test_synth_library_is_deterministic_and_resumes(tmp_path, anny_available):
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.library import load_garment

    first = synth_library(tmp_path / "a", seed=5, spacing=0.02, log=lambda m: None, cloth=False)
    second = synth_library(tmp_path / "b", seed=5, spacing=0.02, log=lambda m: None, cloth=False)
    assert len(first) == len(VARIANTS)
    for a, b in zip(first, second):
        assert (a / "mesh.ply").read_bytes() == (b / "mesh.ply").read_bytes()
        assert (a / "skinning.npz").read_bytes() == (b / "skinning.npz").read_bytes()
    messages = []
    synth_library(tmp_path / "a", seed=5, spacing=0.02, log=messages.append, cloth=False)
    assert all("skipped" in m for m in messages)
    garment = load_garment(first[0])
    assert garment.meta["body"]["pose"] == "t_pose" and garment.meta["licence"].startswith("CC0")
    digest = hashlib.sha256((first[0] / "mesh.ply").read_bytes()).hexdigest()
    assert garment.meta["sha256"] == digest


@pytest.mark.parametrize("category, variant", VARIANTS, ids=[f"{c}-{v}" for c, v in VARIANTS])
def test_synthesized_garments_leave_the_head_hands_and_feet_out(synthesized, making_body, category, variant):
    from lgnprep.garments.synth import Landmarks, extremity_points

    _, vertices, faces = synthesized[category, variant]
    parts = extremity_points(making_body, Landmarks.from_body(making_body), category, variant)
    winding = igl.winding_number(vertices, faces, np.asarray(list(parts.values())))
    assert (winding < 0.5).all(), dict(zip(parts, winding))


def test_a_garment_that_wraps_the_head_is_refused(making_body):
    """The seed-0 library once held a sleeveless dress whose neck cut left a slit: the dress
    went over the head like a hood. Here: the body's 2 cm offset surface opened only below the
    hips, which wraps the head and the hands."""
    from lgnprep.errors import LgnprepError
    from lgnprep.garments.synth import check_extremities

    body = trimesh.Trimesh(making_body.vertices, making_body.faces, process=False)
    shell = body.vertices + 0.02 * body.vertex_normals
    hips = _hip_y(making_body)
    keep = shell[body.faces].min(axis=1)[:, 1] > hips
    with pytest.raises(LgnprepError, match=r"wraps the top of the head \(winding number 0\.9\d*\).*fingertips"):
        check_extremities(shell, body.faces[keep], making_body, "dress", "long", "hood")


def _hip_y(body):
    from lgnprep.garments.synth import Landmarks

    return float(Landmarks.from_body(body).hip[0, 1])


def test_a_batch_retries_a_draw_whose_cut_fails_and_drapes_a_rejected_draw_again(monkeypatch):
    """The rounds of a batch, the engine stubbed: draw 0 of the skirt does not cut (its next draw
    is cut in the same round); draw 0 of the shirt is rejected after the drape, so its draw 1 is
    draped in a second round, alone; the garment of the batch that is made already is draped
    but not written."""
    from types import SimpleNamespace

    from lgnprep.errors import LgnprepError
    from lgnprep.garments import build

    monkeypatch.setattr(build, "_making_body", lambda *a: (SimpleNamespace(), SimpleNamespace(spacing=0.02)))
    monkeypatch.setattr(build.Landmarks, "from_body", staticmethod(lambda body: None))
    monkeypatch.setattr(build, "synthesize_garment",
                        lambda body, distance, category, variant, seed, name, cloth, first, stratum:
                        ({"attempt": first}, None, None, None))

    def cut(vertices, faces, category, body, marks, config, name, sleeved):
        if name == "skirt_00" and draws[name] == 0:
            draws[name] += 1
            raise LgnprepError(f"{name}: remeshing changed the cloth")
        return SimpleNamespace(name=name, drape_item=lambda body: name, scene=lambda draped, body: name, drape_seconds=0.0,
                               sewing=None)

    rounds, draws, written = [], {"skirt_00": 0}, []
    monkeypatch.setattr(build, "cut_cloth", cut)
    monkeypatch.setattr(build, "drape_batch", lambda items, settings: rounds.append(list(items)) or
                        [(f"{item} draped", {}) for item in items])
    monkeypatch.setattr(build, "at_rests", lambda scenes, settings: [{} for _ in scenes])
    shirt_draws = []

    def finish(cut, draped, report, rest, body, config, name):
        if name == "shirt_short_00":
            shirt_draws.append(1)
            if len(shirt_draws) == 1:
                raise LgnprepError(f"{name}: rejected after draping: not settled")
        return draped, None, None, None, {}

    monkeypatch.setattr(build, "finish_cloth", finish)
    monkeypatch.setattr(build, "mesh_topology", lambda faces, count: None)
    monkeypatch.setattr(build, "_finish_garment", lambda out, item, *a, **k: written.append((item[0], a[-1])))
    batch = [("skirt_00", "skirt", None, 1, None), ("shirt_short_00", "shirt", "short", 2, None),
             ("pant_long_00", "pant", "long", 3, None)]
    made = build.make_garments("/nowhere", batch, ["skirt_00", "shirt_short_00"], 0, 0.02, None,
                               build.ClothConfig(patterns="shell"))
    assert rounds == [["skirt_00", "shirt_short_00", "pant_long_00"], ["shirt_short_00"]]
    assert written == [("skirt_00", True), ("pant_long_00", False), ("shirt_short_00", True)]
    rejected = {g: r for g, _, _, r in made}
    assert list(rejected["skirt_00"]) == ["skirt_00 (draw 0)"] and "remeshing" in rejected["skirt_00"]["skirt_00 (draw 0)"]
    assert list(rejected["shirt_short_00"]) == ["shirt_short_00 (draw 0)"]
    assert [g for g, *_ in made] == ["skirt_00", "shirt_short_00"]  # the made garment is not reported


@pytest.mark.parametrize("phenotype", [{"gender": 0.0, "weight": 0.7, "height": 0.3},
                                       {"gender": 1.0, "weight": 0.3, "height": 0.7, "muscle": 0.7},
                                       {"age": 0.7, "proportions": 0.35, "weight": 0.6}])
def test_long_sleeves_reach_the_wrist_long_pants_the_ankle_and_waists_sit_at_the_waist(phenotype):
    """Issue 40, names tell the truth, over other phenotypes in the making pose: at either end of
    its drawn range, a long sleeve's cuff (its opening's centre, along the forearm) lies within 3
    cm of the wrist, a long pant's hems within 3 cm of the ankles, and a pant's waist within 3 cm
    of the natural waist; the hands and feet stay out of the cloth and the openings are the
    category's."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.repair import boundary_loops
    from lgnprep.garments.synth import (LONG_LEG_FRACTION, LONG_SLEEVE_FRACTION, MAKING_POSE, WAIST_ABOVE, BodyDistance,
                                        Landmarks, extremity_points, sample_parameters, synthesize)

    body = make_body(phenotype, pose=MAKING_POSE)
    marks = Landmarks.from_body(body)
    distance = BodyDistance(body, spacing=0.02)
    for category, key, ends in (("shirt", "sleeve_fraction", LONG_SLEEVE_FRACTION), ("pant", "leg_fraction", LONG_LEG_FRACTION)):
        for end, waist in zip(ends, WAIST_ABOVE):
            for draw in range(5):  # as a library does, a draw whose cut is not clean is drawn again
                params = dict(sample_parameters(category, "long", np.random.default_rng(draw)), **{key: end})
                if category == "pant":
                    params["waist_above"] = waist
                vertices, faces = synthesize(body, distance, params)
                centres = [vertices[np.unique(h.ravel())].mean(axis=0) for h, _ in boundary_loops(vertices, faces)]
                if len(centres) == EXPECTED_LOOPS[category]:
                    break
            assert len(centres) == EXPECTED_LOOPS[category]
            ends_at = marks.wrist if category == "shirt" else marks.ankle
            for k in range(2):
                centre = min(centres, key=lambda c: np.linalg.norm(c - ends_at[k]))
                if category == "shirt":
                    axis = (marks.wrist[k] - marks.elbow[k]) / np.linalg.norm(marks.wrist[k] - marks.elbow[k])
                    short = (marks.wrist[k] - centre) @ axis
                else:
                    short = centre[1] - marks.ankle[k][1]
                assert -0.01 <= short <= 0.03, (category, end, k, short)
            if category == "pant":
                assert abs(max(c[1] for c in centres) - marks.waist_y) <= 0.03 + 1e-9
            parts = extremity_points(body, marks, category, "long")
            assert (igl.winding_number(vertices, faces, np.asarray(list(parts.values()))) < 0.5).all(), (category, end)
