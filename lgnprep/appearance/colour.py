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
