"""Orthographic rasterisation at pixel centres, compiled with numba: the geometric passes of the
training views (depth, masks, normals) and the previews.

A triangle covers pixel ``(r, c)`` when the pixel's centre ``(c + 0.5, r + 0.5)`` lies inside
it or on its boundary (both neighbours of a shared edge claim a centre on it); its depth there
is the plane through its corners, in float64. Per pixel the nearest and the farthest covering
triangle are kept (the first of equal depths wins, in the triangles' order): an orthographic
camera sees the nearest, the opposite camera the farthest, both on the same pixel rays. Zero-area
triangles (cloth seen exactly edge-on) cover nothing, :func:`edge_pixels` draws their edges;
triangles with a non-finite corner draw nothing.

These are the rays of the camera model of ``lgnprep.render.views``, the same the GL renderer
samples with one sample per pixel: the depths agree with it to the GL depth buffer's resolution
and the coverage everywhere but at pixel centres within float32 rounding of an edge
(``tests/geometry/test_raster.py``, docs/shards.md).
"""

import numba
import numpy as np

__all__ = ["edge_pixels", "interpolate", "nearest_and_farthest"]


@numba.njit(cache=True, nogil=True)
def _cover(xy, depth, first, near, near_face, far, far_face):
    height, width = near.shape
    for t in range(xy.shape[0]):
        x0, y0 = xy[t, 0, 0], xy[t, 0, 1]
        x1, y1 = xy[t, 1, 0], xy[t, 1, 1]
        x2, y2 = xy[t, 2, 0], xy[t, 2, 1]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area == 0.0 or not (np.isfinite(area) and np.isfinite(depth[t, 0]) and np.isfinite(depth[t, 1])
                               and np.isfinite(depth[t, 2])):
            continue  # flat to the rays, or a non-finite corner: nothing
        # columns whose centre c + 0.5 lies in [min x, max x], rows likewise (clamped to the
        # image before the conversion to int, so that far-off corners cannot overflow it)
        lo_x = max(int(np.ceil(max(min(x0, x1, x2) - 0.5, -1.0))), 0)
        hi_x = min(int(np.floor(min(max(x0, x1, x2) - 0.5, float(width)))), width - 1)
        lo_y = max(int(np.ceil(max(min(y0, y1, y2) - 0.5, -1.0))), 0)
        hi_y = min(int(np.floor(min(max(y0, y1, y2) - 0.5, float(height)))), height - 1)
        for row in range(lo_y, hi_y + 1):
            py = row + 0.5
            for col in range(lo_x, hi_x + 1):
                px = col + 0.5
                a = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) / area
                b = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) / area
                c = 1.0 - a - b
                if a < 0.0 or b < 0.0 or c < 0.0:
                    continue
                z = a * depth[t, 0] + b * depth[t, 1] + c * depth[t, 2]
                if z < near[row, col]:
                    near[row, col] = z
                    near_face[row, col] = first + t
                if z > far[row, col]:
                    far[row, col] = z
                    far_face[row, col] = first + t


def _corners(xy, depth):
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    depth = np.ascontiguousarray(depth, dtype=np.float64)
    if xy.ndim != 3 or xy.shape[1:] != (3, 2) or depth.shape != xy.shape[:2]:
        raise ValueError(f"expected corners (F, 3, 2) and depths (F, 3), got {xy.shape} and {depth.shape}")
    return xy, depth


def nearest_and_farthest(xy, depth, width, height, first=0, out=None):
    """The nearest and farthest triangle on every pixel's ray.

    Parameters
    ----------
    xy : (F, 3, 2) float
        Triangle corners in pixel coordinates, x to the right and y down; pixel ``(r, c)`` is
        centred at ``(c + 0.5, r + 0.5)``.
    depth : (F, 3) float
        The corners' distances along the rays (smaller is nearer).
    width, height : int
    first : int
        The number of the first triangle (they are numbered ``first, first + 1, ...``).
    out : tuple of arrays, optional
        ``(near, far, near_face, far_face)`` to fill in place, already holding what earlier
        triangles left there (e.g. ``inf``, ``-inf``, -1, -1): as returned.

    Returns
    -------
    near, far : (height, width) float64
        Nearest and farthest depth (``inf`` / ``-inf`` where no triangle covers the pixel).
    near_face, far_face : (height, width) int64
        The numbers of the triangles they belong to (-1 where none).
    """
    xy, depth = _corners(xy, depth)
    if out is None:
        out = (np.full((height, width), np.inf), np.full((height, width), -np.inf),
               np.full((height, width), -1, np.int64), np.full((height, width), -1, np.int64))
    near, far, near_face, far_face = out
    if near.shape != (height, width) or not all(a.flags.c_contiguous for a in out):
        raise ValueError(f"out: expected C-contiguous ({height}, {width}) arrays, got {near.shape}")
    _cover(xy, depth, first, near, near_face, far, far_face)
    return near, far, near_face, far_face


@numba.njit(cache=True, nogil=True)
def _interpolate(xy, values, face, out):
    height, width = face.shape
    for row in range(height):
        py = row + 0.5
        for col in range(width):
            t = face[row, col]
            if t < 0:
                continue
            px = col + 0.5
            x0, y0 = xy[t, 0, 0], xy[t, 0, 1]
            x1, y1 = xy[t, 1, 0], xy[t, 1, 1]
            x2, y2 = xy[t, 2, 0], xy[t, 2, 1]
            area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
            a = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) / area
            b = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) / area
            c = 1.0 - a - b
            for k in range(values.shape[2]):
                out[row, col, k] = a * values[t, 0, k] + b * values[t, 1, k] + c * values[t, 2, k]


def interpolate(xy, values, face):
    """Corner values interpolated at the pixel centres of the triangles ``face`` names.

    ``xy (F, 3, 2)``: as :func:`nearest_and_farthest`; ``values (F, 3, K)``: per corner;
    ``face (H, W) int``: a triangle per pixel, -1 for none. Returns ``(H, W, K) float64``, 0
    where ``face`` is -1.
    """
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    values = np.ascontiguousarray(values, dtype=np.float64)
    face = np.ascontiguousarray(face, dtype=np.int64)
    out = np.zeros((*face.shape, values.shape[2]))
    _interpolate(xy, values, face, out)
    return out


@numba.njit(cache=True, nogil=True)
def _segments(xy, hit):
    height, width = hit.shape
    for t in range(xy.shape[0]):
        for e in range(3):
            ax, ay = xy[t, e, 0], xy[t, e, 1]
            bx, by = xy[t, (e + 1) % 3, 0], xy[t, (e + 1) % 3, 1]
            if not (np.isfinite(ax) and np.isfinite(ay) and np.isfinite(bx) and np.isfinite(by)):
                continue
            if abs(bx - ax) >= abs(by - ay):  # x-major: one pixel per column centre crossed
                if ax > bx:
                    ax, ay, bx, by = bx, by, ax, ay
                lo = max(int(np.ceil(max(ax - 0.5, -1.0))), 0)
                hi = min(int(np.ceil(min(bx - 0.5, float(width)))) - 1, width - 1)  # centres in [ax, bx)
                for col in range(lo, hi + 1):
                    y = ay + (col + 0.5 - ax) * (by - ay) / (bx - ax)
                    if 0.0 <= y < height:  # in floats first: no int conversion of a far-off y
                        hit[int(y), col] = True
            else:
                if ay > by:
                    ax, ay, bx, by = bx, by, ax, ay
                lo = max(int(np.ceil(max(ay - 0.5, -1.0))), 0)
                hi = min(int(np.ceil(min(by - 0.5, float(height)))) - 1, height - 1)
                for row in range(lo, hi + 1):
                    x = ax + (row + 0.5 - ay) * (bx - ax) / (by - ay)
                    if 0.0 <= x < width:
                        hit[row, int(x)] = True


def edge_pixels(xy, width, height):
    """``(height, width) bool``: the pixels the triangles' edges are drawn on, one per pixel
    centre crossed along the edge's major axis (the pixel holding the edge there), as GL draws
    one-pixel lines: where cloth seen edge-on is thinner than a pixel and covers no centre.
    ``xy (F, 3, 2)`` as :func:`nearest_and_farthest`."""
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    hit = np.zeros((height, width), bool)
    _segments(xy, hit)
    return hit
