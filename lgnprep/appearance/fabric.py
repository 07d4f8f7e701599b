"""Seeded fabrics: a texture tile of ``TILE_M`` metres that repeats without seams.

Kinds: ``solid`` (a colour with a woven grain), ``stripes`` (two or three colours, 0.5-4 cm,
along or across the grain), ``checks`` (two crossed stripe sets: gingham and plaid), ``print``
(dots or blobs on a ground), ``denim`` (indigo twill: fine diagonal lines, fading noise),
``knit`` (fine vertical ribs and loop noise). Every pattern is periodic over the tile (integer
periods, noise filtered in Fourier space), and carries a roughness for the renderer.
"""

import colorsys

import numpy as np

from lgnprep.appearance.colour import MIN_SKIN_DELTA_E, away_from_skin, lab_to_rgb, rgb_to_lab
from lgnprep.errors import LgnprepError
from lgnprep.io.safety import quote

KINDS = ("solid", "stripes", "checks", "print", "denim", "knit")
#: One texture tile covers this many metres of cloth.
TILE_M = 0.25
TILE_PIXELS = 256


def _colour(rng, saturation=(0.2, 0.9), value=(0.2, 0.95)):
    return list(colorsys.hsv_to_rgb(rng.uniform(0, 1), rng.uniform(*saturation), rng.uniform(*value)))


#: The kinds whose pattern is drawn in two or three colours on a ground (``colours[0]``).
PATTERNED = ("stripes", "checks", "print")
#: A patterned fabric's other colours differ from its ground by at least this CIELAB lightness
#: (Delta L*): drawn independently, a navy print on a black ground vanished in the renders
#: (issue 40: at 256 px the std of the image's Laplacian over a print layer was 1.2-5.7 grey
#: levels for 12 of the demo's 16 print layers; with this floor 10.6-19.3).
MIN_PATTERN_DELTA_L = 35.0


def _lightness_apart(ground, colour, delta=MIN_PATTERN_DELTA_L):
    """``colour`` (sRGB 0-1, a list), or, when its CIELAB lightness lies within ``delta`` of
    ``ground``'s, the colour of the same hue and chroma made lighter or darker (the way it already
    leans first) until it does not; black or white where the gamut stops both. Deterministic:
    no random draw, so the fabric's other draws stay as they were."""
    base, lab = rgb_to_lab(ground), rgb_to_lab(colour)
    if abs(lab[0] - base[0]) >= delta:
        return colour
    order = (1.0, -1.0) if lab[0] >= base[0] else (-1.0, 1.0)
    for sign in order:
        moved = lab_to_rgb([base[0] + sign * (delta + 1.0), lab[1], lab[2]])
        if abs(rgb_to_lab(moved)[0] - base[0]) >= delta:
            return [float(v) for v in moved]
    return [0.0, 0.0, 0.0] if base[0] >= 50 else [1.0, 1.0, 1.0]


def sample_fabric(rng):
    """Fabric parameters (a plain dict, stored in ``garment.yaml``)."""
    kind = KINDS[rng.integers(len(KINDS))]
    fabric = {"kind": kind, "roughness": float(rng.uniform(0.45, 1.0)), "seed": int(rng.integers(2 ** 31))}
    if kind == "denim":
        fabric["colours"] = [list(colorsys.hsv_to_rgb(rng.uniform(0.58, 0.66), rng.uniform(0.45, 0.85),
                                                      rng.uniform(0.25, 0.6))), [0.85, 0.85, 0.88]]
    else:
        fabric["colours"] = [_colour(rng) for _ in range(3)]
        if kind in PATTERNED:
            fabric["colours"] = [fabric["colours"][0]] + [_lightness_apart(fabric["colours"][0], c)
                                                          for c in fabric["colours"][1:]]
    fabric["periods"] = int(rng.integers(3, 26))  # pattern repeats per tile: stripes of 0.5-4 cm
    fabric["across"] = bool(rng.integers(2))  # stripes across the grain (horizontal) or along
    return fabric


#: The colours a fabric's tile reads (``colours[k]``) per kind; stripes read a third when their
#: periods are a multiple of 3 (:func:`fabric_texture`).
_COLOURS_READ = {"solid": 1, "stripes": 2, "checks": 2, "print": 2, "denim": 2, "knit": 1}
#: The allowed range of each number a fabric holds (:func:`sample_fabric` draws inside them).
FABRIC_RANGES = {"roughness": (0.0, 1.0), "seed": (0, 2**32 - 1), "periods": (1, TILE_PIXELS)}


def check_fabric(fabric, source, key="key 'appearance.fabric'"):
    """A fabric read from a file (``garment.yaml``), checked before anything is made of it.

    Parameters
    ----------
    fabric : dict or None
        :func:`sample_fabric`'s keys, and no others (the fabric is copied into every outfit).
    source : str or path
        The file it came from, named by the error with ``key``.

    Returns
    -------
    dict or None
        ``fabric`` itself.

    Raises
    ------
    LgnprepError
        A missing or unknown key, a kind not in :data:`KINDS`, a number outside
        :data:`FABRIC_RANGES`, or colours that are not 1 to 3 RGB triples in [0, 1] (as many as
        the kind reads).
    """
    if fabric is None:
        return None
    expected = ("kind", "roughness", "seed", "colours", "periods", "across")
    if not isinstance(fabric, dict) or set(fabric) != set(expected):
        found = sorted(map(str, fabric)) if isinstance(fabric, dict) else type(fabric).__name__
        raise LgnprepError(f"{source}: {key}: expected a mapping of {', '.join(expected)}, got {quote(found)}")
    if fabric["kind"] not in KINDS:
        raise LgnprepError(f"{source}: {key}.kind {quote(fabric['kind'])}: expected one of {', '.join(KINDS)}")
    for name, (low, high) in FABRIC_RANGES.items():
        value = fabric[name]
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not number or (name != "roughness" and not isinstance(value, int)) or not low <= value <= high:
            raise LgnprepError(f"{source}: {key}.{name} {quote(value)}: outside the allowed range [{low}, {high}]"
                               + ("" if name == "roughness" else " (an integer)"))
    if not isinstance(fabric["across"], bool):
        raise LgnprepError(f"{source}: {key}.across {quote(fabric['across'])}: expected true or false")
    colours = fabric["colours"]
    needed = 3 if fabric["kind"] == "stripes" and fabric["periods"] % 3 == 0 else _COLOURS_READ[fabric["kind"]]
    valid = isinstance(colours, list) and needed <= len(colours) <= 3 and all(
        isinstance(c, list) and len(c) == 3
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 1 for v in c) for c in colours)
    if not valid:
        raise LgnprepError(f"{source}: {key}.colours {quote(colours)}: expected {needed} to 3 RGB triples of "
                           f"numbers in [0, 1] (a {fabric['kind']} with {fabric['periods']} periods reads {needed})")
    return fabric


def _noise(rng, size, cutoff):
    """Periodic noise in about [-1, 1], frequencies up to ``cutoff`` cycles per tile."""
    spectrum = rng.normal(size=(size, size)) + 1j * rng.normal(size=(size, size))
    f = np.fft.fftfreq(size) * size
    radius = np.hypot(f[:, None], f[None, :])
    spectrum *= np.exp(-(radius / cutoff) ** 2)
    field = np.real(np.fft.ifft2(spectrum))
    return field / (np.abs(field).max() + 1e-12)


def fabric_texture(fabric, size=TILE_PIXELS):
    """``(size, size, 3) uint8``: one seamless tile of the fabric."""
    rng = np.random.default_rng(fabric["seed"])
    c = np.asarray(fabric["colours"], np.float64)
    t = np.arange(size) / size  # tile coordinates in [0, 1)
    u, v = np.meshgrid(t, t)
    n = fabric["periods"]
    kind = fabric["kind"]
    grain = 0.06 * _noise(rng, size, size / 4)
    if kind == "solid":
        image = c[0] * (1 + grain)[..., None]
    elif kind == "stripes":
        coordinate = v if fabric["across"] else u
        band = np.floor(coordinate * n * 2).astype(int) % (3 if n % 3 == 0 else 2)
        image = c[band] * (1 + grain)[..., None]
    elif kind == "checks":
        a = (np.floor(u * n) % 2).astype(float)
        b = (np.floor(v * n) % 2).astype(float)
        mix = (a + b) / 2  # 0, 0.5, 1: gingham's three tones
        image = (1 - mix)[..., None] * c[0] + mix[..., None] * c[1]
        image = image * (1 + grain)[..., None]
    elif kind == "print":
        blobs = _noise(rng, size, max(2.0, n / 3))
        dots = (np.sin(2 * np.pi * n / 2 * u) * np.sin(2 * np.pi * n / 2 * v)) > 0.6
        mask = (blobs > 0.45) | dots if rng.integers(2) else blobs > 0.3
        image = np.where(mask[..., None], c[1], c[0]) * (1 + grain)[..., None]
    elif kind == "denim":
        twill = 0.5 + 0.5 * np.sin(2 * np.pi * 64 * (u + v))
        fade = 0.15 * _noise(rng, size, 6)
        image = (c[0] * (0.8 + 0.25 * twill + fade)[..., None]
                 + 0.12 * twill[..., None] * c[1])
    else:  # knit
        ribs = 0.5 + 0.5 * np.cos(2 * np.pi * 48 * u)
        loops = 0.08 * _noise(rng, size, size / 6)
        image = c[0] * (0.82 + 0.22 * ribs + loops)[..., None]
    return (np.clip(image, 0, 1) * 255).round().astype(np.uint8)


def face_colours(fabric, uv):
    """``(F, 3)`` RGB (0-1) of each face: the fabric tile sampled at its UV centroid (for flat
    previews; the renders use the texture itself)."""
    texture = fabric_texture(fabric)
    size = texture.shape[0]
    coords = np.floor((np.asarray(uv).mean(axis=1) / TILE_M % 1.0) * size).astype(int) % size
    return texture[coords[:, 1], coords[:, 0]] / 255.0


def fabric_for_skin(fabric, skin_rgb, distance=None):
    """The fabric of a garment worn by a body of skin tone ``skin_rgb``: its colours that lie
    within :data:`~lgnprep.appearance.colour.MIN_SKIN_DELTA_E` of the skin moved away from it
    (:func:`~lgnprep.appearance.colour.away_from_skin`; ``moved_from_skin`` lists them), the
    fabric itself where none does."""

    if not fabric:
        return fabric
    distance = MIN_SKIN_DELTA_E if distance is None else distance
    colours, moved = [], []
    for k, colour in enumerate(fabric["colours"]):
        new = away_from_skin(colour, skin_rgb, distance)
        if not np.array_equal(new, np.asarray(colour, np.float64)):
            moved.append(k)
        colours.append([float(c) for c in new])
    return dict(fabric, colours=colours, moved_from_skin=moved) if moved else fabric
