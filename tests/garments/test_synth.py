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
