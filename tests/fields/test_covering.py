"""The covering check (``lgnprep inspect``, and ``lgnprep combine`` before it writes) on analytic
outfits: an open tube as the cover, spheres as what it covers. Beside the tube, outside it, the
tube's winding number is about -0.1, so its GIF is 1 there (SPEC.md: a broad region)."""

import numpy as np

from lgnprep.config import SampleFieldsConfig
from lgnprep.fields.inspect import outfit_covering
from lgnprep.geometry.shapes import open_tube, sphere
from lgnprep.geometry.winding import winding_number
from lgnprep.outfits.folder import load_outfit
from tests.reference import write_outfit

CONFIG = SampleFieldsConfig(surface_count=8192, gif_count=512, boundary_count=64, remesh_resolution=96,
                            gif_resolution=24)


def _check(tmp_path, body, cover=None):
    cover = cover or open_tube(0.10, 0.30, 64, 24)
    folder = write_outfit(tmp_path, "o0000_rest", [("body", *body), ("coat", *cover)])
    meta, layers = load_outfit(folder)
    rows, problems = outfit_covering(meta, layers, 3, CONFIG)
    (row,) = rows
    return row, problems


def _two_spheres(inside, beside, centre):
    """One closed body mesh of two spheres: radius ``inside`` at the origin, ``beside`` at ``centre``."""
    a, fa = sphere(inside, 3)
    b, fb = sphere(beside, 3)
    return np.concatenate([a, b + centre]), np.concatenate([fa, fb + len(a)])


def test_the_cover_is_in_its_own_gif_region_beside_it():
    tube = open_tube(0.10, 0.30, 64, 24)
    w = winding_number(*tube, np.array([[0.115, 0.0, 0.0], [0.13, 0.05, 0.0]]))
    assert (w < -0.05).all()  # GIF 1: W (W - 0.75) > 0.01


def test_an_arm_beside_the_cover_faces_it_and_is_not_under_it(tmp_path):
    """A sphere 1.5 cm beside the tube (an arm beside a sleeveless coat) lies outside it, in its GIF
    region, within 5 cm: its samples facing the tube break s_j < s_i, and they are beside the cover,
    not failures. The sphere inside the tube holds."""
    row, problems = _check(tmp_path, _two_spheres(0.07, 0.02, [0.135, 0.0, 0.0]))
    assert problems == [] and row["near_violations"] == 0
    assert row["near_beside"] > 0
    assert row["near"] > row["near_beside"]  # the sphere inside the tube is checked, and holds


def test_a_body_through_its_cover_still_fails(tmp_path):
    """A 12 cm sphere through the 10 cm tube: outside it by up to 2 cm, facing the same way as the
    tube's wall: under the cover, and broken."""
    row, problems = _check(tmp_path, sphere(0.12, 4))
    assert row["near_violations"] > 0 and problems
    assert row["near_beside"] <= 0.05 * row["near_violations"]


def test_a_shallow_poke_through_the_cover_still_fails(tmp_path):
    """A 10.3 cm sphere through the 10 cm tube: 3 mm outside it at the equator."""
    row, problems = _check(tmp_path, sphere(0.103, 4))
    assert row["near_violations"] > 0 and problems
    assert row["near_beside"] == 0


def test_the_swapped_layers_are_not_excused(tmp_path):
    """A wider tube listed as covered by a narrower one: both face outwards, so every sample of the
    wide tube outside the narrow one is a failure, none beside."""
    folder = write_outfit(tmp_path, "o0000_rest", [("body", *sphere(0.05, 3)), ("shirt", *open_tube(0.12, 0.3, 64, 24)),
                                                   ("coat", *open_tube(0.10, 0.3, 64, 24))])
    meta, layers = load_outfit(folder)
    rows, problems = outfit_covering(meta, layers, 3, CONFIG)
    swapped = next(row for row in rows if row["pair"] == [2, 1])
    assert swapped["near_violations"] > 0 and problems
    # only at the tubes' common openings, where the narrow one's rim is not inside the wide one
    assert swapped["near_beside"] <= 0.05 * swapped["near_violations"]


def test_beside_vertices_are_the_patches_outside_that_never_cross_the_cloth():
    """Two spheres under a tube: one beside it (all outside, never crossing), one through its wall
    on the other side: only the first is beside."""
    from lgnprep.geometry.contact import Surface, beside_vertices
    from lgnprep.geometry.sdf import signed_distance
    from lgnprep.geometry.watertight import watertight

    tube = Surface(*open_tube(0.10, 0.30, 64, 24), closed=False)
    ball_v, ball_f = sphere(0.02, 3)
    big_v, big_f = sphere(0.06, 3)
    big_v = big_v + [-0.06, 0.0, 0.0]  # out to x = -12 cm, through the wall at -10 cm
    v = np.concatenate([big_v, ball_v + [0.135, 0.0, 0.0]])
    body = Surface(v, np.concatenate([big_f, ball_f + len(big_v)]), closed=True)
    outside = signed_distance(*watertight(tube.vertices, tube.faces, resolution=96), v) > 0
    got = beside_vertices(body, tube, outside)
    ball = np.arange(len(v)) >= len(big_v)
    assert got[ball].all()
    assert outside[~ball].any() and not got[~ball].any()
    assert not beside_vertices(body, tube, np.zeros(len(v), bool)).any()  # nothing outside: nothing beside
