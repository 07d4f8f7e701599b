"""Light rigs, fixed in the world for all of an outfit's views: a key light, a fill, a rim or a
sky, and ambient light, each with its direction, colour temperature and intensity."""

import numpy as np

from lgnprep.appearance.colour import kelvin_rgb

RIGS = ("studio", "daylight", "overcast", "indoor")


def _direction(azimuth_deg, elevation_deg):
    """Unit vector *towards* the light (+Z is in front of the person, +Y up)."""
    a, e = np.radians(azimuth_deg), np.radians(elevation_deg)
    return [float(np.sin(a) * np.cos(e)), float(np.sin(e)), float(np.cos(a) * np.cos(e))]


def sample_lights(rng):
    """``{"rig", "lights": [{"direction", "rgb", "intensity"}, ...], "ambient": [r, g, b]}``."""
    rig = RIGS[rng.integers(len(RIGS))]
    key_azimuth = rng.uniform(-180, 180)

    def light(azimuth, elevation, kelvin, intensity):
        return {"direction": _direction(azimuth, elevation), "kelvin": float(kelvin),
                "rgb": [float(c) for c in kelvin_rgb(kelvin)], "intensity": float(intensity)}

    if rig == "studio":
        key = rng.uniform(2.5, 4.0)
        lights = [light(key_azimuth, rng.uniform(20, 50), rng.uniform(4500, 6500), key),
                  light(key_azimuth + 180 + rng.uniform(-40, 40), rng.uniform(0, 30), rng.uniform(4500, 7000),
                        key * rng.uniform(0.25, 0.6)),
                  light(key_azimuth + 180, rng.uniform(30, 60), rng.uniform(5000, 8000), rng.uniform(0.5, 1.5))]
        ambient = rng.uniform(0.08, 0.2)
    elif rig == "daylight":
        lights = [light(key_azimuth, rng.uniform(30, 70), rng.uniform(5000, 6500), rng.uniform(4.0, 6.0))]
        ambient = rng.uniform(0.25, 0.45)
    elif rig == "overcast":
        lights = [light(key_azimuth, rng.uniform(50, 85), rng.uniform(6500, 7500), rng.uniform(1.0, 2.0)),
                  light(key_azimuth + 180, rng.uniform(10, 40), rng.uniform(6500, 7500), rng.uniform(0.5, 1.0))]
        ambient = rng.uniform(0.4, 0.6)
    else:  # indoor
        lights = [light(key_azimuth, rng.uniform(15, 45), rng.uniform(2700, 3500), rng.uniform(2.0, 3.5)),
                  light(key_azimuth + rng.uniform(90, 270), rng.uniform(0, 30), rng.uniform(3000, 4500),
                        rng.uniform(0.5, 1.2))]
        ambient = rng.uniform(0.15, 0.3)
    sky = kelvin_rgb(rng.uniform(6500, 9000) if rig == "daylight" else 6000)
    return {"rig": rig, "lights": lights, "ambient": [float(ambient * c) for c in sky]}
