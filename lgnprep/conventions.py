"""Conventions of lgnprep, stated once.

Every stage imports these names instead of repeating literals, and every output file carries
:func:`as_attributes` in its metadata.

- Units are metres.
- +Y is up and the person faces +Z (right-handed, so +X is the person's left).
- A signed distance is negative inside a surface and positive outside. (trimesh's
  ``signed_distance`` is the opposite: positive inside. lgnprep never uses it for ground truth.)
- Geometry is computed in float64; stored fields are float32; indices are int64.
"""

UNITS = "m"
UP_AXIS = "+Y"
FRONT_AXIS = "+Z"
SDF_SIGN = "negative inside"

#: Metres per unit of each accepted input unit.
UNIT_SCALE = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001}

#: Open-region threshold ``w_h`` of SPEC.md (any value in (0.5, 1)).
W_H = 0.75
#: Offset ``delta`` of the GIF formula.
GIF_DELTA = 0.01
#: The covering check (SPEC.md, ``lgnprep inspect``): samples this close to an inner surface must
#: satisfy s_j < s_i (from the clearance)...
COVER_NEAR_INNER = 0.001
#: ...where the cover is near: the GIF region of a garment reaches far past its openings (the
#: hands 29 cm from a short coat are in its GIF region, measured), and there nothing covers them.
COVER_NEAR = 0.05


def as_attributes():
    """The conventions as a flat dict, for HDF5/JSON attributes of every output."""
    return {
        "units": UNITS,
        "up_axis": UP_AXIS,
        "front_axis": FRONT_AXIS,
        "sdf_sign": SDF_SIGN,
    }
