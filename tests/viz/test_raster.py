import numpy as np

from lgnprep.viz.raster import rasterize


def _rectangle(x0, y0, x1, y1, depth):
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)
    return corners[[[0, 1, 2], [0, 2, 3]]], np.full((2, 3), depth)


def test_a_rectangle_covers_exactly_the_pixel_centres_inside_it():
    xy, depth = _rectangle(2.2, 3.7, 9.6, 8.4, 0.0)
    image, covered = rasterize(xy, depth, np.ones((2, 3)) * 0.5, 16, 12)
    rows, cols = np.mgrid[0:12, 0:16] + 0.5
    expected = (cols > 2.2) & (cols < 9.6) & (rows > 3.7) & (rows < 8.4)
    assert np.array_equal(covered, expected)
    assert np.all(image[covered] == 0.5) and np.all(image[~covered] == 1.0)


def test_the_nearer_triangle_wins_whatever_the_drawing_order():
    near_xy, near_depth = _rectangle(0, 0, 6, 6, 2.0)
    far_xy, far_depth = _rectangle(3, 3, 10, 10, 1.0)
    colours = np.array([[1, 0, 0]] * 2 + [[0, 0, 1]] * 2, dtype=float)
    for order in ([0, 1, 2, 3], [2, 3, 0, 1]):
        xy = np.concatenate([near_xy, far_xy])[order]
        depth = np.concatenate([near_depth, far_depth])[order]
        image, _ = rasterize(xy, depth, colours[order], 12, 12)
        assert np.array_equal(image[4, 4], [1, 0, 0])  # both cover it: the near one shows
        assert np.array_equal(image[8, 8], [0, 0, 1])  # only the far one


def test_a_triangle_with_a_nan_corner_draws_nothing():
    xy, depth = _rectangle(1, 1, 6, 6, 0.0)
    xy[0, 1, 0] = np.nan
    _, covered = rasterize(xy, depth, np.ones((2, 3)) * 0.5, 8, 8)
    only_second, _ = _rectangle(1, 1, 6, 6, 0.0)
    _, expected = rasterize(only_second[1:], depth[1:], np.ones((1, 3)) * 0.5, 8, 8)
    assert np.array_equal(covered, expected) and covered.any()
