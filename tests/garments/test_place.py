"""Issue 42: a garment made in another frame places itself back on anny.

Each garment of our own library (every synthesized variant) and DiffAvatar's T-shirt, polo and
dress from ../shared/realdata is moved as a file from elsewhere would be: its origin at the
pelvis, turned about the vertical (180 degrees among the turns) and tilted 5-10 degrees off it,
scaled by 0.85-1.15 as if made for another body. Placed again, it must come back where it was:
the median vertex distance to the original under 1 cm (our fitted garments), or to its
placement from its own file (the loose ones, and the real garments, which have no original on
anny).
"""

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from tests.reference import realdata_dir

#: Turns about the vertical (degrees) of the five moves of each garment.
TURNS = (180.0, -135.0, 90.0, -60.0, 25.0)


def moves(seed):
    """Five moves ``(rotation (3, 3), scale)``: each turn of :data:`TURNS`, a tilt of 5-10 degrees
    about a horizontal axis drawn from ``seed``, a scale in 0.85-1.15."""
    rng = np.random.default_rng(seed)
    result = []
    for turn in TURNS:
        axis = np.array([rng.normal(), 0.0, rng.normal()])
        tilt = Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.radians(rng.uniform(5.0, 10.0)))
        result.append(((tilt * Rotation.from_euler("y", turn, degrees=True)).as_matrix(), rng.uniform(0.85, 1.15)))
    return result


def _pelvis(body):
    from lgnprep.garments.synth import Landmarks

    return Landmarks.from_body(body).hip.mean(axis=0)


#: Garments of the library that fit the body closely enough for the fit to pin their scale.
FITTED = [("shirt", "none"), ("shirt", "short"), ("shirt", "long"), ("dress", "none"), ("dress", "long"),
          ("pant", "long"), ("pant", "short"), ("skirt", None)]
#: The loose ones (place.py's docstring): placed the same from every frame, 2-3 cm off where they were made.
LOOSE = [("coat", "none"), ("coat", "short"), ("coat", "long"), ("dress", "short")]


def _sleeve(category, variant):
    return variant if category in ("shirt", "coat", "dress") else None


@pytest.mark.parametrize("category,variant", FITTED)
def test_a_garment_moved_to_another_frame_places_itself_back(synthesized, making_body, category, variant):
    from lgnprep.garments.place import place_on_body

    _, vertices, faces = synthesized[category, variant]
    pelvis = _pelvis(making_body)
    errors = []
    for k, (rotation, scale) in enumerate(moves(FITTED.index((category, variant)))):
        moved = scale * (vertices - pelvis) @ rotation.T
        placed, fit = place_on_body(moved, faces, category, _sleeve(category, variant), making_body,
                                    f"{category}_{variant} move {k}")
        errors.append(np.median(np.linalg.norm(placed - vertices, axis=1)))
        assert fit["scale"] * scale == pytest.approx(1.0, abs=0.03), (k, fit["scale"] * scale)
    assert max(errors) < 0.01, np.round(np.array(errors) * 100, 2)


@pytest.mark.parametrize("category,variant", LOOSE)
def test_a_loose_garment_is_placed_the_same_from_any_frame(synthesized, making_body, category, variant):
    """Two moves each (the turn of 180 degrees among them): the same placement as from the
    garment's own frame, within 1 cm (median)."""
    from lgnprep.garments.place import place_on_body

    _, vertices, faces = synthesized[category, variant]
    sleeve = _sleeve(category, variant)
    first, _ = place_on_body(vertices, faces, category, sleeve, making_body, f"{category}_{variant}")
    pelvis = _pelvis(making_body)
    for k, (rotation, scale) in enumerate(moves(20 + LOOSE.index((category, variant)))[:2]):
        placed, _ = place_on_body(scale * (vertices - pelvis) @ rotation.T, faces, category, sleeve, making_body,
                                  f"{category}_{variant} move {k}")
        assert np.median(np.linalg.norm(placed - first, axis=1)) < 0.01, k


@pytest.mark.parametrize("name,units,category,count,bound", [("da_tshirt.obj", "cm", "shirt", 5, 0.01),
                                                              ("da_polo.obj", "cm", "shirt", 5, 0.01),
                                                              ("da_dress_shortsleeve.obj", "dm", "dress", 2, 0.015)])
def test_a_real_garment_moved_to_another_frame_places_itself_back(name, units, category, count, bound):
    """DiffAvatar's garments (made on another body, in cm or dm) are placed on the rest-pose
    body once from their files, then from moved copies: each lands within 1 cm (median) of the
    first placement; the loose dress within 1.5 cm (1.1 measured: which of its 40,000 vertices
    lie above the hips, and so are fitted, depends a little on the start)."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.place import place_on_body
    from lgnprep.io.mesh import load_mesh

    body = make_body(pose="rest")
    mesh = load_mesh(realdata_dir() / name, units=units)
    vertices, faces = mesh.vertices, mesh.faces
    first, _ = place_on_body(vertices, faces, category, "short", body, name)
    centre = vertices.mean(axis=0)
    for k, (rotation, scale) in enumerate(moves(99)[:count]):
        moved = scale * (vertices - centre) @ rotation.T + [0.1, -0.9, 0.2]
        placed, _ = place_on_body(moved, faces, category, "short", body, f"{name} move {k}")
        assert np.median(np.linalg.norm(placed - first, axis=1)) < bound, k


def test_up_is_read_off_the_openings_not_the_files_axes(synthesized):
    """Garments lying along the file's Z axis (a Z-up file): their up is found along Z, and
    along -Z when they lie the other way, unless the openings leave the sign open (an open coat)."""
    from lgnprep.garments.place import up_axis

    lying = Rotation.from_euler("x", 90.0, degrees=True).as_matrix()  # +Y to +Z
    for category, variant in (("shirt", "short"), ("pant", "long"), ("dress", "none"), ("skirt", None),
                              ("coat", "long")):
        _, vertices, faces = synthesized[category, variant]
        up, sure = up_axis(vertices @ lying.T, faces, category, variant)
        assert abs(up @ [0.0, 0.0, 1.0]) > 0.95, (category, variant, up)
        assert sure == (category != "coat")
        if sure:
            assert up @ [0.0, 0.0, 1.0] > 0.95
            upside_down, _ = up_axis(vertices @ (-lying).T, faces[:, ::-1], category, variant)
            assert upside_down @ [0.0, 0.0, -1.0] > 0.95, (category, variant, upside_down)


def test_a_z_up_shirt_in_millimetres_imports_upright(synthesized, tmp_path):
    """The whole import: a shirt written Z-up, in mm, turned half round, placed back upright
    within 1 cm (median), without the fit."""
    from lgnprep.garments.build import import_garment
    from lgnprep.garments.library import load_garment

    _, vertices, faces = synthesized["shirt", "short"]
    turn = Rotation.from_euler("x", 90.0, degrees=True) * Rotation.from_euler("y", 180.0, degrees=True)
    moved = 1000.0 * (vertices - vertices.mean(axis=0)) @ turn.as_matrix().T
    path = tmp_path / "zup.ply"
    trimesh.Trimesh(moved, faces, process=False).export(path)
    garment = load_garment(import_garment(path, "shirt", tmp_path / "lib", sleeve="short", units="mm",
                                          body="anny:pose=t_pose", fit=False))
    assert np.median(np.linalg.norm(garment.vertices - vertices, axis=1)) < 0.01
    placement = garment.meta["placement"]
    assert abs(placement["tilt_deg"] - 90.0) < 3.0 and placement["up_axis_in_file"][2] > 0.95
