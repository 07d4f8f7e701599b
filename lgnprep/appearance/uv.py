"""Texture coordinates of a garment: a per-face box projection in metres.

Each face takes the plane its normal points across most (x, y or z) and its corners' two other
coordinates, in metres, as UV; a fabric texture then repeats at its real scale on the torso,
the sleeves and the legs alike, with seams only where the projection changes. Computed once, in
the pose the garment is made in, and carried with the cloth into every pose.
"""

import numpy as np

#: Per-face UV of each projection plane: the two coordinates kept, by dominant normal axis.
_KEEP = {0: (2, 1), 1: (0, 2), 2: (0, 1)}


def box_uv(vertices, faces):
    """``(F, 3, 2) float32``: UV (metres) of each face's three corners."""
    tri = vertices[faces]  # (F, 3, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    axis = np.argmax(np.abs(normal), axis=1)
    uv = np.empty((len(faces), 3, 2), np.float32)
    for dominant, (a, b) in _KEEP.items():
        rows = axis == dominant
        uv[rows] = tri[rows][..., [a, b]]
    return uv
