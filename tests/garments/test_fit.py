"""Issue 42: an imported garment is fitted to anny by the cloth simulator (lgnprep/garments/fit.py)."""

import numpy as np
import pytest
import trimesh

from lgnprep.errors import LgnprepError
from tests.reference import realdata_dir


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
    # remeshed into cloth triangles: the marching cubes' slivers gone
    remeshed = cloth["remesh"]
    assert remeshed["faces_in_file"] == len(faces) and remeshed["faces"] == len(garment.faces)
    assert remeshed["smallest_angle_in_file_deg"] < 10.0 <= remeshed["smallest_angle_deg"]
    # folds finer than its triangles are lost to the remesh: a little of the area (5% measured)
    file_area = trimesh.Trimesh(small, faces, process=False).area
    assert remeshed["area_in_file_m2"] == pytest.approx(file_area, rel=1e-9)
    assert 0.9 * file_area < remeshed["area_m2"] <= file_area
    # its rest shape: its own (remeshed) shape, let out by the scale it reports: each face's
    # flat area is the scale squared times its area, over the garment
    scale = cloth["rest_scale"]
    assert 1.1 < scale < 1.4
    flat = garment.pattern[:, 1] - garment.pattern[:, 0], garment.pattern[:, 2] - garment.pattern[:, 0]
    flat_area = 0.5 * (flat[0][:, 0] * flat[1][:, 1] - flat[0][:, 1] * flat[1][:, 0])
    assert (flat_area > 0).all()
    assert flat_area.sum() == pytest.approx(scale ** 2 * remeshed["area_m2"], rel=1e-4)  # the file holds float32
    stretch = stretch_summary(garment.vertices, garment.faces, garment.pattern)
    assert stretch["p95"] <= 1.10 and 0.97 <= stretch["median"] <= 1.04 and stretch["max"] <= 2.0
    assert stretch == pytest.approx(cloth["stretch"], abs=1e-6)
    assert cloth["drape"]["seam_edges"] == 0  # its own shape at rest: no edge is a hinge
    assert cloth["drape"]["simulated_seconds"] > 0.0 and cloth["rest_check"]["rest_fraction"] >= 0.95


def _tube(radius=0.15, height=0.5, around=240, up=6, hole=None):
    """An open tube (a capped tube with its caps removed) along Y, triangulated in thin strips:
    ``around`` x ``up`` quads split in two (slivers: 0.4 cm by 10 cm); ``hole``: the quad
    (column, row) left out, a third opening."""
    angle = np.linspace(0.0, 2.0 * np.pi, around, endpoint=False)
    height_at = np.linspace(0.0, height, up + 1)
    vertices = np.array([[radius * np.cos(a), y, radius * np.sin(a)] for y in height_at for a in angle])
    faces = []
    for row in range(up):
        for column in range(around):
            if hole == (column, row):
                continue
            a, b = row * around + column, row * around + (column + 1) % around
            faces += [[a, a + around, b], [b, a + around, b + around]]
    return vertices, np.array(faces, np.int64)


def test_a_garment_is_remeshed_into_even_cloth_triangles_on_its_own_surface():
    """What a file's triangles do not give a simulator: the tube's slivers (angles of 2°) become
    even triangles of the library's edge on the same surface, with the same two openings; a
    file without slivers, no finer than the library, is draped on its own triangles."""
    from lgnprep.garments.fit import FIT_EDGE, cloth_mesh, smallest_angles
    from lgnprep.geometry import mesh_topology

    vertices, faces = _tube()
    assert smallest_angles(vertices, faces).min() < 3.0
    out, out_faces, report = cloth_mesh(vertices, faces, "tube")
    assert report["edge_m"] == FIT_EDGE and report["faces_in_file"] == len(faces) and report["faces"] == len(out_faces)
    assert smallest_angles(out, out_faces).min() >= 10.0 and report["smallest_angle_deg"] >= 10.0
    lengths = _edges(out[out_faces])
    assert 0.8 * FIT_EDGE <= np.median(lengths) <= 1.25 * FIT_EDGE
    radius = np.hypot(out[:, 0], out[:, 2])
    assert np.abs(radius - 0.15).max() < 0.002  # on the tube: 2 cm chords sag 0.3 mm
    assert out[:, 1].min() == pytest.approx(0.0, abs=1e-6) and out[:, 1].max() == pytest.approx(0.5, abs=1e-6)
    topology = mesh_topology(out_faces, len(out))
    assert topology.boundary_loops == 2 and topology.non_manifold_edges == 0
    # a file coarser than the library, with slivers, is remeshed at its own density
    coarse, coarse_faces = _tube(around=60, up=2)
    assert cloth_mesh(coarse, coarse_faces)[2]["edge_m"] > 3 * FIT_EDGE
    # triangles a simulator takes as they are (no sliver, not finer than the cloth's) are kept
    kept, kept_faces = _tube(around=40, up=12)
    same = cloth_mesh(kept, kept_faces)
    assert same[2]["remeshed"] is False and same[0] is kept and same[1] is kept_faces


def test_a_remesh_keeps_a_narrow_opening_or_the_fit_is_refused_by_name(monkeypatch):
    """A slit (0.4 by 8 cm) is narrower than the library's merge of close vertices (a quarter of
    the edge), which closes it: the remesh merges less and keeps it. A remesh that closes an
    opening whatever it merges is refused instead of draping a garment with an opening fewer."""
    from lgnprep.garments import fit
    from lgnprep.geometry import mesh_topology

    vertices, faces = _tube(hole=(5, 3))
    assert mesh_topology(faces, len(vertices)).boundary_loops == 3
    out, out_faces, report = fit.cloth_mesh(vertices, faces, "slit")
    assert mesh_topology(out_faces, len(out)).boundary_loops == 3 and report["merge"] < fit.MERGES[0]
    closed = _tube()
    monkeypatch.setattr(fit, "remesh", lambda vertices, faces, edge, merge: closed)
    with pytest.raises(LgnprepError, match=r"slit: remeshed for the cloth simulator at 2.0 cm, it has 2 openings "
                                           r"\(the file 3\) and 0 non-manifold edges"):
        fit.cloth_mesh(vertices, faces, "slit")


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


def test_diffavatars_dress_is_remeshed_and_fitted(tmp_path):
    """DiffAvatar's short-sleeved dress (39,435 faces at 6 mm, slivers of 1.7 degrees, in dm,
    made on another body) imports with the fit: remeshed into the library's cloth, placed
    within 1.5 cm (median residual), draped within the cloth limits, nothing inside the body.
    Before the remesh it did not settle in 3 s (a face 2.56 times its rest size)."""
    import yaml

    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.build import import_garment
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.pattern import stretch_summary
    from lgnprep.geometry import signed_distance

    folder = import_garment(realdata_dir() / "da_dress_shortsleeve.obj", "dress", tmp_path / "lib", sleeve="short",
                            units="dm", licence="MIT")
    meta = yaml.safe_load((folder / "garment.yaml").read_text())
    cloth = meta["cloth"]
    assert cloth["remesh"]["faces_in_file"] == 39435 and 3000 < cloth["remesh"]["faces"] < 8000
    assert meta["placement"]["median_residual_m"] <= 0.015
    assert cloth["penetration_before_set_off_m"] <= 0.004 and cloth["self_intersecting_faces"] == 0
    garment = load_garment(folder)
    stretch = stretch_summary(garment.vertices, garment.faces, garment.pattern)
    assert stretch["p95"] <= 1.10 and 0.97 <= stretch["median"] <= 1.04 and stretch["max"] <= 2.0
    body = make_body(pose="rest")
    assert signed_distance(body.vertices, body.faces, garment.vertices).min() >= 0.0
    assert garment.meta["boundary_loops"] == 4


@pytest.mark.skipif(not __import__("os").environ.get("LGNPREP_PONCHO"),
                    reason="DiffAvatar's poncho is not shipped: LGNPREP_PONCHO=path/to/meshes/poncho.obj runs it")
def test_diffavatars_poncho_imports_with_the_fit_and_combines(tmp_path):
    """Issue 42's garment from elsewhere (DiffAvatar's ``meshes/poncho.obj``, MIT, cm; fetch the
    repository and point ``LGNPREP_PONCHO`` at it): placed from its file within 1.5 cm, fitted
    with nothing inside the body before any set-off, and combined in two poses with 0 crossings."""
    import json
    import os

    import yaml

    from lgnprep.cli import main
    from lgnprep.garments.build import import_garment

    folder = import_garment(os.environ["LGNPREP_PONCHO"], "shirt", tmp_path / "lib", sleeve="short", units="cm",
                            licence="MIT")
    meta = yaml.safe_load((folder / "garment.yaml").read_text())
    assert meta["placement"]["median_residual_m"] <= 0.015
    assert meta["cloth"]["penetration_before_set_off_m"] == 0.0 and meta["cloth"]["inside_before_set_off"] == 0
    rules = tmp_path / "rules.yaml"
    rules.write_text("combinations:\n  - name: shirt\n    layers: [shirt]\n")
    assert main(["combine", str(tmp_path / "lib"), "--poses", "rest,walk", "--count", "1", "--rules", str(rules),
                 "--out", str(tmp_path / "outfits")]) == 0
    summary = json.loads((tmp_path / "outfits" / "combine_summary.json").read_text())
    assert summary["written"] == 2 and summary["pairs_written"]["shirt over body"]["crossings_after"] == 0
