"""Intersection correction and penetration measurement against analytic shapes."""

import numpy as np
import pytest

from lgnprep.geometry.sdf import signed_distance
from lgnprep.geometry.shapes import open_tube, sphere
from lgnprep.geometry.watertight import watertight
from lgnprep.geometry.contact import PENETRATION_TOLERANCE, Surface, penetration
from lgnprep.outfits.correct import correct_layer

CLEARANCE = 0.003


def _tube(radius, height=0.6, sections=96, rings=48):
    vertices, faces = open_tube(radius, height, sections, rings)
    return Surface(vertices, faces, closed=False)


def test_separate_layers_measure_zero():
    outer, inner = _tube(0.12), Surface(*sphere(0.1, 4), closed=True)
    report = penetration(outer, inner)
    assert report.penetration_m == 0 and report.crossings == 0
    assert report.min_gap_m == pytest.approx(0.02, abs=2e-3)
    corrected = correct_layer(outer, [inner], CLEARANCE)
    assert corrected.iterations == 0 and corrected.moved_vertices == 0
    assert np.array_equal(corrected.vertices, outer.vertices)


def test_body_through_garment_is_corrected_locally():
    """A sphere of radius 12 cm pokes 2 cm through a 10 cm open tube (a garment too tight)."""
    outer, inner = _tube(0.10), Surface(*sphere(0.12, 4), closed=True)
    before = penetration(outer, inner)
    # analytic: the sphere's equator lies 2 cm outside the tube wall (polygon: up to the chord)
    assert 0.02 <= before.inner_outside_m <= 0.02 + 0.1 * (1 - np.cos(np.pi / 96)) + 1e-6
    assert before.crossings > 0
    corrected = correct_layer(outer, [inner], CLEARANCE)
    after = penetration(outer.with_vertices(corrected.vertices), inner)
    assert corrected.converged
    assert after.penetration_m < PENETRATION_TOLERANCE and after.crossings == 0
    assert after.min_gap_m >= 0.9 * CLEARANCE
    # vertices far from the conflict (more than 6 rings of 1.25 cm beyond the sphere) untouched
    far = np.abs(outer.vertices[:, 1]) > 0.12 + 6 * 0.6 / 48 + 0.01
    assert far.sum() > 500
    assert np.abs(corrected.vertices[far] - outer.vertices[far]).max() <= 1e-9
    # and the correction is no uniform inflation: the mid-height wall moved ~2 cm + clearance
    # from the sphere's mesh, whose faces lie up to their centroids' depth inside r = 12 cm
    radius = np.linalg.norm(corrected.vertices[:, [0, 2]], axis=1)
    middle = np.abs(outer.vertices[:, 1]) < 0.01
    facets = 0.12 - np.linalg.norm(inner.vertices[inner.faces].mean(axis=1), axis=1).min()
    assert 0 < facets < 2e-4
    assert 0.12 + 0.9 * CLEARANCE - facets <= radius[middle].min() <= 0.12 + 2 * CLEARANCE


def test_inner_garment_poking_through_its_cover():
    """An inner tube with a bump pokes through an outer tube; only the bump's region moves."""
    inner_v, inner_f = open_tube(0.10, 0.6, 96, 48)
    angle = np.arctan2(inner_v[:, 2], inner_v[:, 0])
    bump = 0.025 * np.exp(-((inner_v[:, 1] / 0.05) ** 2 + (angle / 0.4) ** 2))
    inner_v = inner_v * (1 + bump / 0.10)[:, None] * [1, 0, 1] + inner_v * [0, 1, 0]
    inner = Surface(inner_v, inner_f, closed=False)
    outer = _tube(0.11)
    before = penetration(outer, inner)
    assert before.inner_outside_m == pytest.approx(0.015, abs=1e-3)  # 10 + 2.5 - 11 cm
    corrected = correct_layer(outer, [inner], CLEARANCE)
    moved = np.linalg.norm(corrected.vertices - outer.vertices, axis=1) > 0
    after = penetration(outer.with_vertices(corrected.vertices), inner)
    assert after.penetration_m < PENETRATION_TOLERANCE and after.crossings == 0
    assert 0 < moved.sum() < 0.25 * len(moved)
    outer_angle = np.arctan2(outer.vertices[:, 2], outer.vertices[:, 0])
    assert np.abs(outer_angle[moved]).max() < 1.6  # the back of the tube did not move


def test_a_shallow_poke_lifts_the_face_by_the_poke_not_by_the_edge_below_it():
    """A long thin spike pokes 1 mm through the middle of a coarse tube's face: the face is lifted
    by the clearance and the 1 mm, not by the 5 cm of the spike's edge that lies under it."""
    outer = _tube(0.10, height=0.3, sections=12, rings=7)
    corners = outer.vertices[outer.faces[0]]
    centre = corners.mean(axis=0)
    normal = outer.face_normals()[0]
    side = np.cross(normal, [0.0, 1.0, 0.0])
    poke = 0.001
    spike = np.array([centre + poke * normal, centre - 0.05 * normal + 0.004 * side,
                      centre - 0.05 * normal - 0.004 * side + [0, 0.004, 0],
                      centre - 0.05 * normal - 0.004 * side - [0, 0.004, 0]])
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
    if np.linalg.det(spike[[1, 2, 3]] - spike[0]) > 0:  # outward-facing triangles
        faces = faces[:, ::-1]
    inner = Surface(spike, faces, closed=True)
    before = penetration(outer, inner)
    assert before.crossings > 0 and before.inner_outside_m == pytest.approx(poke, abs=2e-4)
    # steps of up to 5 cm: the lift is what was asked for, not the step's cap
    corrected = correct_layer(outer, [inner], CLEARANCE, rings=2, max_step=0.05)
    after = penetration(outer.with_vertices(corrected.vertices), inner)
    assert corrected.converged and after.crossings == 0 and after.penetration_m < PENETRATION_TOLERANCE
    moved = np.linalg.norm(corrected.vertices - outer.vertices, axis=1)
    # the spike's distance gradient tilts the lift at the face's corners, so it takes a second
    # step (about 7 mm in all); lifted by the edge's deep end, it moved 5 cm
    assert CLEARANCE <= moved.max() <= 2 * (CLEARANCE + poke)


def test_reported_depth_agrees_with_the_watertight_sdf():
    """Independent check: the outer garment's watertight remesh and libigl's SDF."""
    outer, inner = _tube(0.10), Surface(*sphere(0.115, 4), closed=True)
    report = penetration(outer, inner)
    remesh_v, remesh_f = watertight(outer.vertices, outer.faces, resolution=128)
    sdf = signed_distance(remesh_v, remesh_f, inner.vertices)
    # inner vertices well inside the tube's height: their nearest outer surface is the cloth
    beside_cloth = np.abs(inner.vertices[:, 1]) < 0.2
    independent = max(sdf[beside_cloth].max(), 0.0)
    assert report.inner_outside_m == pytest.approx(independent, abs=2e-4)
    assert report.inner_outside_m == pytest.approx(0.015, abs=1e-3)


def test_hand_beside_a_garment_is_not_penetration():
    """A closed shape outside the cloth that never crosses it is not counted."""
    outer = _tube(0.10, height=0.3)
    ball_v, ball_f = sphere(0.03, 3)
    inner = Surface(ball_v + [0.15, 0.0, 0.0], ball_f, closed=True)  # beside the tube, outside
    report = penetration(outer, inner)
    assert report.crossings == 0 and report.penetration_m == 0


@pytest.mark.parametrize("closed", [True, False], ids=["body", "garment"])
def test_remembered_distances_equal_fresh_queries(closed):
    from lgnprep.geometry.contact import RememberedDistance, distance_to

    vertices, faces = sphere(radius=0.2, subdivisions=3) if closed else open_tube(sections=32, rings=6)
    surface = Surface(vertices, faces, closed=closed)
    rng = np.random.default_rng(2)
    points = rng.uniform(-0.3, 0.3, (5000, 3))
    remembered = RememberedDistance(surface)
    for _ in range(3):
        got = remembered(points)
        for a, b in zip(got, distance_to(surface, points)):
            assert np.array_equal(a, b)
        got[0][:] = 0  # the caller may write into what it gets
        moved = rng.random(len(points)) < 0.1
        points = points.copy()
        points[moved] += rng.normal(0, 0.01, (moved.sum(), 3))
    # inside shared_work what it remembered is shared: a query of the same bytes finds it
    from lgnprep.geometry.contact import _RESULTS, shared_distance_to, shared_work

    with shared_work():
        remembered = RememberedDistance(surface)
        remembered(points)
        points = points + rng.normal(0, 0.01, points.shape) * (rng.random((len(points), 1)) < 0.1)
        got = remembered(points)
        kept = len(_RESULTS.items)
        shared = shared_distance_to(surface, points.copy())
        assert len(_RESULTS.items) == kept  # found, not computed again
        for a, b, c in zip(got, shared, distance_to(surface, points)):
            assert np.array_equal(a, b) and np.array_equal(a, c)
    assert not _RESULTS.items and not _RESULTS.remembered  # dropped with the block


def test_surfaces_of_equal_content_share_their_queries_inside_shared_work():
    from lgnprep.geometry.contact import _RESULTS, _crossing_edges, crossing_edges, shared_work

    outer, inner = _tube(0.10), Surface(*sphere(0.12, 4), closed=True)
    twin = Surface(outer.vertices.copy(), outer.faces.copy(), closed=False)
    assert twin.key == outer.key
    moved = outer.with_vertices(outer.vertices + [0.0, 1e-9, 0.0])
    assert moved.key != outer.key
    assert Surface(outer.vertices, outer.faces, closed=True).key != outer.key
    crossing_edges(inner, outer)
    assert not _RESULTS.items  # outside shared_work: nothing kept
    with shared_work():
        with shared_work():  # nested: the same store
            crossing_edges(inner, outer)
        assert len(_RESULTS.items) == 1
        _check_sharing(outer, twin, inner)
    assert not _RESULTS.items  # dropped with the outermost block


def _check_sharing(outer, twin, inner):
    from lgnprep.geometry.contact import _RESULTS, _crossing_edges, crossing_edges

    # a repeated query gives the fresh result, and a copy the caller may write into
    fresh = _crossing_edges(inner, outer, outer.ray_engine())
    assert len(fresh[0]) > 0
    first = crossing_edges(inner, outer)
    first[0][:] = -1
    first[2][:] = np.nan
    kept = len(_RESULTS.items)
    for a, b in zip(crossing_edges(inner, twin), fresh):  # the twin's bytes: found, not cast again
        assert np.array_equal(a, b)
    assert len(_RESULTS.items) == kept
    # and another surface's query is not mistaken for it
    assert len(crossing_edges(inner, _tube(0.15))[0]) == 0


def test_a_held_waist_pushed_over_a_bump_is_widened_smoothly_and_nothing_else_changes():
    """A skirt-like tube whose top ring a drape holds, over an inner tube with a bump that pokes
    through it below the ring: the correction alone kinks the held ring where the bump is; as held
    (combine._correct_held) the ring moves out at least as far, as one smooth bulge, and every
    vertex that is not held ends where the correction alone put it."""
    from lgnprep.geometry.contact import Surface
    from lgnprep.geometry.shapes import open_tube
    from lgnprep.outfits.combine import _correct_held, correct_and_untangle

    sections = 48
    inner_vertices, inner_faces = open_tube(radius=0.10, height=0.40, sections=sections, rings=21)
    angle = np.arctan2(inner_vertices[:, 2], inner_vertices[:, 0])
    bump = 0.05 * np.exp(-(angle / 0.35) ** 2 - ((inner_vertices[:, 1] - 0.14) / 0.05) ** 2)
    radial = inner_vertices[:, [0, 2]] / np.linalg.norm(inner_vertices[:, [0, 2]], axis=1)[:, None]
    inner_vertices[:, [0, 2]] += radial * bump[:, None]
    outer_vertices, outer_faces = open_tube(radius=0.12, height=0.30, sections=sections, rings=16)
    held = np.flatnonzero(np.isclose(outer_vertices[:, 1], 0.15))
    assert len(held) == sections
    inner = Surface(inner_vertices, inner_faces, closed=False)
    outer = Surface(outer_vertices, outer_faces, closed=False)
    correction = (0.003, 60, 6)

    alone = correct_and_untangle(outer, [inner], *correction)[0].vertices
    widened = _correct_held(outer, [inner], held, correction, None).vertices

    unit = outer_vertices[held][:, [0, 2]] / 0.12

    def out(vertices):  # how far each held vertex moved out from the axis, in the horizontal plane
        return np.einsum("ij,ij->i", vertices[held][:, [0, 2]] - outer_vertices[held][:, [0, 2]], unit)

    pushed, smooth = out(alone), out(widened)
    assert pushed.max() > 0.01  # the bump pushed the held ring out (the check can fail)
    assert np.all(smooth >= pushed - 1e-12)
    order = np.argsort(np.arctan2(outer_vertices[held, 2], outer_vertices[held, 0]))

    def worst_step(values):
        ordered = values[order]
        return np.abs(np.diff(np.append(ordered, ordered[0]))).max()

    assert worst_step(smooth) < 0.5 * worst_step(pushed), (worst_step(smooth), worst_step(pushed))
    free = np.setdiff1d(np.arange(len(outer_vertices)), held)
    assert np.array_equal(widened[free], alone[free])
    assert np.array_equal(widened[held][:, 1], outer_vertices[held][:, 1])  # a held ring keeps its height
