"""Issue 42: an imported garment is fitted to anny by the cloth simulator (lgnprep/garments/fit.py)."""

import numpy as np
import pytest
import trimesh

from lgnprep.errors import LgnprepError


def _edges(corners):
    """``(F, 3)`` edge lengths of triangles given by their corners ``(F, 3, D)``."""
    return np.linalg.norm(corners - np.roll(corners, -1, axis=1), axis=2)


def test_each_face_laid_flat_keeps_its_edges_its_winding_and_the_grain(synthesized):
    from lgnprep.garments.fit import own_shape_pattern

    _, vertices, faces = synthesized["dress", "short"]
    pattern = own_shape_pattern(vertices, faces)
    assert np.allclose(_edges(pattern), _edges(vertices[faces]), rtol=1e-10, atol=1e-12)
    first, second = pattern[:, 1] - pattern[:, 0], pattern[:, 2] - pattern[:, 0]
    assert (first[:, 0] * second[:, 1] - first[:, 1] * second[:, 0] > 0).all()  # positive area: Style3D keeps it
    # a face standing upright keeps the vertical as its grain: its flat y is its height
    corners = vertices[faces]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    upright = np.abs(normal[:, 1]) < 0.05 * np.linalg.norm(normal, axis=1)
    assert upright.sum() > 100
    assert np.allclose(pattern[upright][:, :, 1] - pattern[upright][:, :1, 1],
                       corners[upright][:, :, 1] - corners[upright][:, :1, 1], atol=1e-4)


@pytest.fixture(scope="module")
def shrunk(synthesized, tmp_path_factory):
    """The short-sleeved shirt shrunk by 0.78 about its middle, so that about two thirds of it
    lie inside the T-pose body, written as a file, and imported where it lies, with the fit."""
    from lgnprep.garments.build import import_garment

    _, vertices, faces = synthesized["shirt", "short"]
    middle = vertices.mean(axis=0)
    small = middle + 0.78 * (vertices - middle)
    root = tmp_path_factory.mktemp("shrunk")
    path = root / "small.ply"
    trimesh.Trimesh(small, faces, process=False).export(path)
    folder = import_garment(path, "shirt", root / "lib", sleeve="short", body="anny:pose=t_pose", place="none")
    return small, faces, folder


def test_a_garment_shrunk_into_the_body_is_let_out_and_draped_out_of_it(shrunk):
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.pattern import stretch_summary
    from lgnprep.geometry import signed_distance

    small, faces, folder = shrunk
    garment = load_garment(folder)
    cloth = garment.meta["cloth"]
    body = make_body(pose="t_pose")
    assert 0.6 <= cloth["before"]["inside_fraction"] <= 0.8  # measured before anything moved it
    assert signed_distance(body.vertices, body.faces, small).min() < -0.02
    assert signed_distance(body.vertices, body.faces, garment.vertices).min() >= 0.0  # 0 vertices inside
    assert cloth["penetration_before_set_off_m"] <= 0.004 and cloth["inside_before_set_off"] <= 0.01 * len(small)
    # its rest shape: its own shape, let out by the scale it reports
    scale = cloth["rest_scale"]
    assert 1.1 < scale < 1.4
    assert np.allclose(_edges(garment.pattern), scale * _edges(small[faces]), rtol=1e-3)  # the file holds float32
    stretch = stretch_summary(garment.vertices, faces, garment.pattern)
    assert stretch["p95"] <= 1.10 and 0.97 <= stretch["median"] <= 1.04 and stretch["max"] <= 2.0
    assert stretch == pytest.approx(cloth["stretch"], abs=1e-6)
    assert cloth["drape"]["seam_edges"] == 0  # its own shape at rest: no edge is a hinge
    assert cloth["drape"]["simulated_seconds"] > 0.0 and cloth["rest_check"]["rest_fraction"] >= 0.95
    assert not np.array_equal(garment.vertices, small)


def test_a_fit_whose_drape_returns_its_start_is_refused(synthesized, making_body, monkeypatch):
    """The checks can fail: a drape that hands back the garment as it started, claiming to have
    settled, is refused: the start is not at rest (a shell hanging in the air falls)."""
    from lgnprep.garments import fit
    from lgnprep.garments.drape import DrapeSettings

    _, vertices, faces = synthesized["shirt", "short"]

    def no_drape(start, faces, pattern, pinned, body_vertices, body_faces, settings, log):
        return start.copy(), {"settled_fraction": 1.0, "simulated_seconds": 1.0, "settings": DrapeSettings().as_dict(),
                              "seam_edges": 0}

    monkeypatch.setattr(fit, "drape", no_drape)
    with pytest.raises(LgnprepError, match=r"shirt: the fit on the body: rejected after draping: not at rest.*--no-fit imports"):
        fit.fit_by_cloth(vertices, faces, "shirt", making_body, name="shirt")


def test_a_garment_too_small_to_let_out_is_refused_by_name(synthesized, making_body):
    from lgnprep.garments.fit import fit_by_cloth

    _, vertices, faces = synthesized["shirt", "short"]
    middle = vertices.mean(axis=0)
    with pytest.raises(LgnprepError, match=r"tiny: .*% of it lies inside the body, and grown by 1.4 .* still"):
        fit_by_cloth(middle + 0.45 * (vertices - middle), faces, "shirt", making_body, name="tiny")


def test_no_fit_keeps_the_placed_garment(synthesized, tmp_path):
    """``garments import --no-fit``: placed, not draped: no rest shape written, no fit recorded."""
    import yaml

    from lgnprep.cli import main

    _, vertices, faces = synthesized["shirt", "short"]
    path = tmp_path / "shirt.ply"
    trimesh.Trimesh(vertices * 100.0, faces, process=False).export(path)
    assert main(["garments", "import", str(path), "--category", "shirt", "--sleeve", "short", "--units", "cm",
                 "--body", "anny:pose=t_pose", "--no-fit", "--out", str(tmp_path / "lib")]) == 0
    folder = tmp_path / "lib" / "shirt"
    meta = yaml.safe_load((folder / "garment.yaml").read_text())
    assert "cloth" not in meta and not (folder / "pattern.npy").exists() and meta["placement"]["scale"] > 0.9


def test_a_pattern_laid_face_by_face_has_no_seams_and_a_sewn_one_keeps_its_own(synthesized, making_body):
    """An imported garment's rest shape, laid face by face: no edge of it is a seam; a library
    garment's sewn panels keep their seams, in the same model."""
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.engine import Cloth, Scene, _Model, laid_face_by_face
    from lgnprep.garments.fit import own_shape_pattern
    from lgnprep.garments.pattern import flatten, panel_labels
    from lgnprep.garments.synth import Landmarks

    _, vertices, faces = synthesized["skirt", None]
    own = own_shape_pattern(vertices, faces)
    sewn = flatten(vertices, faces, panel_labels(vertices, faces, "skirt", Landmarks.from_body(making_body), False),
                   "skirt")
    assert laid_face_by_face(own) and not laid_face_by_face(sewn)
    none = np.zeros(0, np.int64)
    model = _Model([Scene((Cloth(vertices, faces, own, none), Cloth(vertices + [0.0, 0.0, 1.0], faces, sewn, none)),
                          making_body.vertices, making_body.faces)], DrapeSettings(), "cpu")
    first = model.model.edge_indices.numpy()[:, 2] < len(vertices)
    assert model.seams[first].sum() == 0 and model.seams[~first].sum() > 10
