"""The pixel-centre rasteriser against brute force: coverage, depth planes, nearest/farthest,
interpolation and edge pixels."""

import numpy as np
import pytest

from lgnprep.geometry.raster import edge_pixels, interpolate, nearest_and_farthest

W, H = 40, 30


def _centres():
    rows, cols = np.mgrid[0:H, 0:W]
    return cols + 0.5, rows + 0.5


def _random_triangles(count, seed):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-5, [W + 5, H + 5], size=(count, 3, 2))
    plane = rng.uniform(-1, 1, size=(count, 3))  # depth = a x + b y + c per triangle
    depth = plane[:, 0, None] * xy[..., 0] + plane[:, 1, None] * xy[..., 1] + plane[:, 2, None] * 10
    return xy, depth, plane


def _inside(tri, px, py, slack):
    """Brute force: the centre on the inner side of the three edges (either winding)."""
    signs = []
    for i in range(3):
        (ax, ay), (bx, by) = tri[i], tri[(i + 1) % 3]
        signs.append((bx - ax) * (py - ay) - (by - ay) * (px - ax))
    signs = np.stack(signs)
    inside = (signs >= -slack).all(axis=0) | (signs <= slack).all(axis=0)
    near_edge = (np.abs(signs) <= slack).any(axis=0)
    return inside, near_edge


def test_each_triangle_covers_the_pixel_centres_inside_it_at_its_plane_depth():
    xy, depth, plane = _random_triangles(60, seed=1)
    px, py = _centres()
    for t in range(len(xy)):
        near, far, near_face, far_face = nearest_and_farthest(xy[t:t + 1], depth[t:t + 1], W, H, first=t)
        inside, near_edge = _inside(xy[t], px, py, slack=1e-9)
        covered = np.isfinite(near)
        assert np.array_equal(covered[~near_edge], inside[~near_edge]), t
        assert np.array_equal(near_face >= 0, covered) and (near_face[covered] == t).all()
        expected = plane[t, 0] * px + plane[t, 1] * py + plane[t, 2] * 10
        assert np.abs(near[covered] - expected[covered]).max(initial=0) < 1e-9
        assert np.array_equal(near[covered], far[covered]) and np.array_equal(near_face, far_face)


def test_nearest_and_farthest_of_many_triangles_are_the_brute_force_minimum_and_maximum():
    xy, depth, plane = _random_triangles(40, seed=2)
    px, py = _centres()
    near, far, near_face, far_face = nearest_and_farthest(xy, depth, W, H)
    depths = np.full((len(xy), H, W), np.nan)
    ambiguous = np.zeros((H, W), bool)
    for t in range(len(xy)):
        inside, near_edge = _inside(xy[t], px, py, slack=1e-9)
        depths[t][inside] = (plane[t, 0] * px + plane[t, 1] * py + plane[t, 2] * 10)[inside]
        ambiguous |= near_edge
    some = ~np.isnan(depths).all(axis=0) & ~ambiguous
    assert np.allclose(near[some], np.where(np.isnan(depths), np.inf, depths).min(axis=0)[some], atol=1e-9)
    assert np.allclose(far[some], np.where(np.isnan(depths), -np.inf, depths).max(axis=0)[some], atol=1e-9)
    rows, cols = np.nonzero(some)
    assert np.allclose(depths[near_face[rows, cols], rows, cols], near[rows, cols], atol=1e-9)
    assert np.allclose(depths[far_face[rows, cols], rows, cols], far[rows, cols], atol=1e-9)
    assert np.isinf(near[np.isnan(depths).all(axis=0) & ~ambiguous]).all()


def test_filling_in_place_continues_where_earlier_triangles_left_off():
    xy, depth, _ = _random_triangles(30, seed=3)
    whole = nearest_and_farthest(xy, depth, W, H)
    out = nearest_and_farthest(xy[:12], depth[:12], W, H)
    nearest_and_farthest(xy[12:], depth[12:], W, H, first=12, out=out)
    for a, b in zip(whole, out):
        assert np.array_equal(a, b)


def test_flat_and_non_finite_triangles_cover_nothing():
    flat = np.array([[[1.0, 1.0], [20.0, 10.0], [39.0, 19.0]]])  # collinear: seen edge-on
    assert (nearest_and_farthest(flat, np.zeros((1, 3)), W, H)[2] < 0).all()
    nan = np.array([[[1.0, 1.0], [30.0, 2.0], [np.nan, 25.0]]])
    assert (nearest_and_farthest(nan, np.zeros((1, 3)), W, H)[2] < 0).all()
    huge = np.array([[[-1e30, -1e30], [1e30, -1e30], [0.0, 1e30]]])  # far-off corners: clamped, whole image
    assert (nearest_and_farthest(huge, np.zeros((1, 3)), W, H)[2] == 0).all()
    assert not edge_pixels(huge, W, H).any()  # its edges pass far outside the image
    with pytest.raises(ValueError, match=r"\(F, 3, 2\)"):
        nearest_and_farthest(np.zeros((2, 3)), np.zeros((2, 3)), W, H)


def test_interpolation_reproduces_a_linear_function():
    xy, depth, _ = _random_triangles(20, seed=4)
    values = np.stack([3 * xy[..., 0] - xy[..., 1], xy[..., 1] + 7], axis=-1)  # (F, 3, 2), linear in x, y
    _, _, face, _ = nearest_and_farthest(xy, depth, W, H)
    out = interpolate(xy, values, face)
    px, py = _centres()
    covered = face >= 0
    assert np.abs(out[covered, 0] - (3 * px - py)[covered]).max() < 1e-9
    assert np.abs(out[covered, 1] - (py + 7)[covered]).max() < 1e-9
    assert (out[~covered] == 0).all()


def test_edge_pixels_hold_one_pixel_per_centre_crossed_along_the_major_axis():
    horizontal = np.array([[[1.2, 3.7], [9.8, 3.7], [9.8, 3.7]]])  # two edges along y = 3.7, one a point
    hit = edge_pixels(horizontal, W, H)
    expected = np.zeros((H, W), bool)
    expected[3, 1:10] = True  # column centres 1.5 ... 9.5 lie in [1.2, 9.8)
    assert np.array_equal(hit, expected)
    # a steep segment: one pixel per row centre, the column holding the segment there
    steep = np.array([[[5.0, 2.0], [9.0, 22.0], [5.0, 2.0]]])
    hit = edge_pixels(steep, W, H)
    rows = np.arange(2, 22)
    cols = np.floor(5.0 + (rows + 0.5 - 2.0) * 4.0 / 20.0).astype(int)
    expected = np.zeros((H, W), bool)
    expected[rows, cols] = True
    assert np.array_equal(hit, expected)
    # cloth seen edge-on covers no centre, its edges are still drawn: a connected line of pixels
    flat = np.array([[[1.0, 1.0], [20.0, 10.0], [39.0, 19.0]]])
    hit = edge_pixels(flat, W, H)
    assert hit.sum(axis=0)[1:39].min() >= 1 and hit.sum() == 38
