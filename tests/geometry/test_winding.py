import numpy as np
import pytest
import trimesh

from lgnprep.geometry import winding_number, winding_occupancy
from lgnprep.geometry.shapes import demo_tshirt, open_tube, sphere
from tests.reference import assert_close, brute_force_winding


def _queries(vertices, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    pad = 0.3 * (hi - lo).max()
    return rng.uniform(lo - pad, hi + pad, size=(n, 3))


@pytest.mark.parametrize(
    "mesh", [open_tube(sections=24, rings=5), sphere(subdivisions=2)], ids=["tube", "sphere"]
)
def test_exact_matches_brute_force_solid_angles(mesh):
    vertices, faces = mesh
    points = _queries(vertices, 2000, seed=1)
    assert_close(winding_number(vertices, faces, points, exact=True),
                 brute_force_winding(vertices, faces, points), 1e-9, "exact winding")


def test_closed_sphere_is_one_inside_zero_outside():
    vertices, faces = sphere(radius=0.2, subdivisions=3)
    rng = np.random.default_rng(2)
    directions = rng.normal(size=(500, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    inside = directions * rng.uniform(0, 0.15, size=(500, 1))
    outside = directions * rng.uniform(0.25, 1.0, size=(500, 1))
    assert_close(winding_number(vertices, faces, inside, exact=True), np.ones(500), 1e-9)
    assert_close(winding_number(vertices, faces, outside, exact=True), np.zeros(500), 1e-9)


def test_fast_agrees_with_exact_on_a_garment():
    vertices, faces = demo_tshirt(spacing=0.02)
    points = _queries(vertices, 20000, seed=3)
    fast = winding_number(vertices, faces, points)
    exact = winding_number(vertices, faces, points, exact=True)
    assert_close(fast, exact, 5e-3, "fast vs exact winding")
    distance = np.abs(trimesh.proximity.signed_distance(trimesh.Trimesh(vertices, faces), points))
    away = distance > 0.01
    assert away.sum() > 15000
    agree = np.mean((fast[away] > 0.5) == (exact[away] > 0.5))
    assert agree > 0.999, f"occupancy agreement {agree:.5f} away from the surface"


def test_tube_axis_matches_closed_form_and_occupancy_is_w_minus_half():
    radius, height = 0.1, 0.4
    vertices, faces = open_tube(radius=radius, height=height, sections=96, rings=9)
    y = np.linspace(-0.6, 0.6, 41)
    points = np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=1)
    w = winding_number(vertices, faces, points, exact=True)
    # Solid angle of a cylinder wall seen from its axis, over 4 pi.
    top, bottom = height / 2 - y, height / 2 + y
    expected = 0.5 * (top / np.hypot(top, radius) + bottom / np.hypot(bottom, radius))
    assert_close(w, expected, 2e-3, "winding number on the tube axis")
    # a second evaluation: libigl sums the triangles in parallel, so the last bits may differ
    assert_close(winding_occupancy(vertices, faces, points, exact=True), w - 0.5, 1e-12)


def test_batches_give_the_same_answer():
    vertices, faces = sphere(subdivisions=2)
    points = _queries(vertices, 1000, seed=4)
    assert np.array_equal(
        winding_number(vertices, faces, points, batch_size=97),
        winding_number(vertices, faces, points),
    )


def test_rejects_bad_arrays():
    vertices, faces = sphere(subdivisions=1)
    with pytest.raises(ValueError, match=r"points: expected shape \(N, 3\)"):
        winding_number(vertices, faces, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="NaN"):
        winding_number(vertices, faces, np.full((2, 3), np.nan))
    with pytest.raises(ValueError, match="indices must lie"):
        winding_number(vertices, faces + len(vertices), np.zeros((1, 3)))


def test_cached_hierarchy_gives_libigls_values_in_any_order():
    """Winding builds libigl's fast-winding hierarchy once and queries in Morton order: the
    same numbers, bit for bit, as one fast_winding_number call per query set."""
    from lgnprep.geometry.winding import Winding, spatial_order

    vertices, faces = demo_tshirt(spacing=0.02)
    points = _queries(vertices, 30000, seed=4)
    winding = Winding(vertices, faces)
    assert np.array_equal(winding(points), winding_number(vertices, faces, points))
    assert np.array_equal(winding(points[:100]), winding_number(vertices, faces, points[:100]))
    assert np.array_equal(winding(points, reorder=False), winding_number(vertices, faces, points))
    # libigl's exact sums differ from call to call in the order its threads add ~4,000 solid
    # angles: measured up to 2.8e-13 here and above 1e-12 on the CI machine; 1e-10 bounds any
    # order's rounding (N eps sum|terms|) and is seven orders below the GIF's FINE_MARGIN
    assert np.allclose(winding(points, exact=True), winding_number(vertices, faces, points, exact=True),
                       rtol=0, atol=1e-10)
    order = spatial_order(points)
    assert sorted(order.tolist()) == list(range(len(points)))  # a permutation
    steps = np.linalg.norm(np.diff(points[order], axis=0), axis=1)
    assert np.median(steps) < 0.2 * np.median(np.linalg.norm(np.diff(points, axis=0), axis=1))


def test_finer_accuracy_error_is_within_a_fifth_of_the_gif_fine_margin():
    """The GIF's second pass (accuracy scale 4) must be well inside FINE_MARGIN of exact, its third
    (scale 8) well inside FINEST_MARGIN, as the first (scale 2) is inside EXACT_MARGIN."""
    from lgnprep.fields.sample import EXACT_MARGIN, FINE_ACCURACY, FINE_MARGIN, FINEST_ACCURACY, FINEST_MARGIN
    from lgnprep.geometry.winding import Winding

    vertices, faces = demo_tshirt(spacing=0.02)
    rng = np.random.default_rng(5)
    points = np.concatenate([_queries(vertices, 20000, seed=5),
                             vertices[rng.integers(0, len(vertices), 20000)] + rng.normal(0, 0.02, (20000, 3))])
    winding = Winding(vertices, faces)
    exact = winding_number(vertices, faces, points, exact=True)
    coarse = np.abs(winding(points) - exact).max()
    fine = np.abs(winding(points, accuracy=FINE_ACCURACY) - exact).max()
    finest = np.abs(winding(points, accuracy=FINEST_ACCURACY) - exact).max()
    assert coarse < EXACT_MARGIN / 4 and fine < FINE_MARGIN / 5 and fine < coarse / 10
    assert finest < FINEST_MARGIN / 5 and finest < fine / 5
