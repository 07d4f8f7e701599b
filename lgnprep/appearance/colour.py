"""Colours: skin tones over a wide range, colour temperatures of light."""

import numpy as np

#: Skin tones from very light to very dark (linear-ish RGB 0-1), a monotone ramp to interpolate.
SKIN_RAMP = np.array([
    [0.97, 0.84, 0.76], [0.93, 0.76, 0.64], [0.85, 0.64, 0.50], [0.72, 0.51, 0.37],
    [0.55, 0.37, 0.25], [0.40, 0.26, 0.17], [0.27, 0.17, 0.11],
])


def skin_tone(rng):
    """A skin colour (RGB 0-1): a point along :data:`SKIN_RAMP`, slightly warmed or cooled."""
    t = rng.uniform(0, len(SKIN_RAMP) - 1)
    k = min(int(t), len(SKIN_RAMP) - 2)
    colour = (1 - (t - k)) * SKIN_RAMP[k] + (t - k) * SKIN_RAMP[k + 1]
    return np.clip(colour * rng.uniform(0.95, 1.05, 3), 0, 1)


def kelvin_rgb(kelvin):
    """The RGB (0-1, the largest channel 1) of black-body light at ``kelvin`` (1,000-40,000 K),
    by a fit of the Planckian locus in sRGB."""
    t = np.clip(kelvin, 1000, 40000) / 100.0
    red = 1.0 if t <= 66 else 1.292936 * (t - 60) ** -0.1332047592
    green = 0.39008158 * np.log(t) - 0.63184144 if t <= 66 else 1.129890 * (t - 60) ** -0.0755148492
    blue = 1.0 if t >= 66 else (0.0 if t <= 19 else 0.54320679 * np.log(t - 10) - 1.19625409)
    rgb = np.clip([red, green, blue], 0, 1)
    return rgb / rgb.max()


#: Fabric colours keep at least this CIELAB distance (Delta E 1976) from the outfit's skin tone:
#: a print blotch of skin colour reads as a hole in the cloth (issue 30).
MIN_SKIN_DELTA_E = 25.0
_WHITE = np.array([0.95047, 1.0, 1.08883])
_RGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])


def rgb_to_lab(rgb):
    """CIELAB (D65) of sRGB colours in 0-1, ``(..., 3)``."""
    rgb = np.clip(np.asarray(rgb, np.float64), 0, 1)
    linear = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    xyz = linear @ _RGB_TO_XYZ.T / _WHITE
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def lab_to_rgb(lab):
    """sRGB in 0-1 (clipped) of CIELAB colours, ``(..., 3)``."""
    lab = np.asarray(lab, np.float64)
    fy = (lab[..., 0] + 16) / 116
    f = np.stack([fy + lab[..., 1] / 500, fy, fy - lab[..., 2] / 200], -1)
    xyz = np.where(f > 6 / 29, f ** 3, 3 * (6 / 29) ** 2 * (f - 4 / 29)) * _WHITE
    linear = np.clip(xyz @ np.linalg.inv(_RGB_TO_XYZ).T, 0, 1)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)


def delta_e(a, b):
    """CIELAB distance (Delta E 1976) between sRGB colours in 0-1."""
    return np.linalg.norm(rgb_to_lab(a) - rgb_to_lab(b), axis=-1)


def away_from_skin(colour, skin, distance=MIN_SKIN_DELTA_E):
    """``colour`` (sRGB 0-1), or, when it lies within ``distance`` (Delta E) of ``skin``, the
    colour moved directly away from the skin in CIELAB until it does not (darker or lighter
    where the gamut stops the direct way). Deterministic."""
    colour = np.asarray(colour, np.float64)
    if delta_e(colour, skin) >= distance:
        return colour
    lab, skin_lab = rgb_to_lab(colour), rgb_to_lab(skin)
    away = lab - skin_lab
    norm = np.linalg.norm(away)
    directions = [away / norm] if norm > 1e-9 else []
    lighter = 1.0 if skin_lab[0] < 50 else -1.0
    directions += [np.array([lighter, 0.0, 0.0]), np.array([-lighter, 0.0, 0.0])]
    for direction in directions:
        for step in np.linspace(distance, 3 * distance, 9):
            moved = lab_to_rgb(skin_lab + (step + 1) * direction)
            if delta_e(moved, skin) >= distance:
                return moved
    return np.zeros(3) if skin_lab[0] > 50 else np.ones(3)  # black or white: never near a skin tone
