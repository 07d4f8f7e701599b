"""Previews through the z-buffer rasteriser (:mod:`lgnprep.geometry.raster`): flat-shaded
triangles, the nearest surface per pixel centre.

matplotlib draws a mesh as one polygon per triangle, sorted back to front: 2 s for an outfit's
200,000 triangles (and wrong where the sort by mean depth fails); this takes milliseconds.
"""

import numpy as np

from lgnprep.geometry.raster import nearest_and_farthest


def rasterize(xy, depth, colour, width, height, background=1.0):
    """Image ``(height, width, 3) float32`` of triangles given in pixel coordinates.

    ``xy (F, 3, 2)``: corners, x to the right and y down, pixel ``(r, c)`` centred at
    ``(c + 0.5, r + 0.5)``; ``depth (F, 3)``: larger is nearer the viewer; ``colour (F, 3)``
    in [0, 1]. Triangles with a non-finite corner draw nothing. Also returns the covered mask
    ``(height, width) bool``.
    """
    _, _, _, nearest = nearest_and_farthest(xy, depth, width, height)  # the largest depth is the nearest
    covered = nearest >= 0
    image = np.full((height, width, 3), background, dtype=np.float32)
    image[covered] = np.asarray(colour, dtype=np.float32)[nearest[covered]]
    return image, covered
