"""A small z-buffer rasteriser for previews (orthographic, flat-shaded, compiled with numba).

matplotlib draws a mesh as one polygon per triangle, sorted back to front: 2 s for an outfit's
200,000 triangles. Here each triangle fills the pixels whose centres it covers, the nearest
surface wins per pixel, in a few milliseconds. For pictures only: nothing measured comes from it.
"""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _fill(xy, depth, colour, image, zbuffer):
    height, width = zbuffer.shape
    for t in range(xy.shape[0]):
        x0, y0 = xy[t, 0, 0], xy[t, 0, 1]
        x1, y1 = xy[t, 1, 0], xy[t, 1, 1]
        x2, y2 = xy[t, 2, 0], xy[t, 2, 1]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area == 0.0:
            continue
        lo_x = max(int(np.floor(min(x0, x1, x2))), 0)
        hi_x = min(int(np.ceil(max(x0, x1, x2))), width - 1)
        lo_y = max(int(np.floor(min(y0, y1, y2))), 0)
        hi_y = min(int(np.ceil(max(y0, y1, y2))), height - 1)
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
                if z > zbuffer[row, col]:
                    zbuffer[row, col] = z
                    for k in range(3):
                        image[row, col, k] = colour[t, k]


def rasterize(xy, depth, colour, width, height, background=1.0):
    """Image ``(height, width, 3) float32`` of triangles given in pixel coordinates.

    ``xy (F, 3, 2)``: corners, x to the right and y down, pixel ``(r, c)`` centred at
    ``(c + 0.5, r + 0.5)``; ``depth (F, 3)``: larger is nearer the viewer; ``colour (F, 3)``
    in [0, 1]. Also returns the covered mask ``(height, width) bool``.
    """
    image = np.full((height, width, 3), background, dtype=np.float32)
    zbuffer = np.full((height, width), -np.inf)
    xy, depth, colour = (np.asarray(a, dtype=np.float64) for a in (xy, depth, colour))
    finite = np.isfinite(xy).all(axis=(1, 2)) & np.isfinite(depth).all(axis=1)  # a NaN corner draws nothing
    _fill(np.ascontiguousarray(xy[finite]), np.ascontiguousarray(depth[finite]),
          np.ascontiguousarray(colour[finite], dtype=np.float32), image, zbuffer)
    return image, np.isfinite(zbuffer)
