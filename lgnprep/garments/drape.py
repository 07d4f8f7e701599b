"""Draping a garment on the body with an existing cloth engine: newton's ``SolverStyle3D``.

The cloth is the garment's mesh, sewn (seam vertices shared), with its flat panels
(:mod:`lgnprep.garments.pattern`) as the rest shape: newton's Style3D cloth takes 2-D panel
coordinates per face corner (``style3d.add_cloth_mesh(panel_verts=..., panel_indices=...)``), so
the cloth is at rest only where it lies as flat as its pattern. Gravity pulls it down, the
body (a static triangle mesh) and the cloth itself collide, and the waist of skirts and pants
is held where it is while the rest settles. The simulation stops once
:attr:`DrapeSettings.settle_fraction` of the vertices move slower than
:attr:`DrapeSettings.settle_speed` (after at least ``min_seconds``), or at ``max_seconds``.

Why this engine (docs/garments.md, measured on a 2-core CPU): it runs on stock ``warp-lang``,
collides with a triangle-mesh body, takes the panels as the rest shape and keeps cloth
within a few per cent of its pattern lengths; newton's VBD needed many substeps and stretched
28% at a pinned waist; Genesis' PBD remeshes the cloth; MuJoCo's flex collides with a mesh only
through its convex hull.

Results are cached by content (:func:`drape_key`: the cloth, its pattern, the pins, the body,
the settings and the engine's version) under ``<cache>/drape/``; a rerun reads them back. An
entry is checked before it is used (:func:`check_entry`: its arrays' headers, the cloth's vertex
and face counts, finite positions, a sha256 of its own content stored in it, the report's
types, edges within :data:`ENTRY_STRETCH` of the pattern's); a bad one is simulated again and
replaced, with a line. A cache that cannot be written warns once and the drape is kept.

Every number of :class:`DrapeSettings` that a file can set (a garment.yaml's
``cloth.config.drape``) is range-checked by :meth:`DrapeSettings.from_dict`
(:data:`SETTINGS_RANGES`, and at most :data:`MAX_SOLVER_STEPS` solver steps per drape).
"""

import hashlib
import json
import math
import sys
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from lgnprep.body.anny_body import cache_dir
from lgnprep.errors import ConfigError, LgnprepError
from lgnprep.garments.engine import Cloth, Scene, engine_version, simulate_scenes
from lgnprep.garments.pattern import edge_stretch
from lgnprep.io.arrays import read_npz
from lgnprep.io.atomic import atomic_path
from lgnprep.io.safety import quote

#: Format of a cached drape (bump when what is stored changes).
CACHE_VERSION = 3


@dataclass(frozen=True)
class DrapeSettings:
    """The cloth and the simulation (SI units; the fabric: a mid-weight cotton)."""

    fps: int = 60  # collision detection once per frame
    # 5 substeps of 4 non-linear iterations of 5 conjugate-gradient iterations: against Style3D's
    # 10 linear iterations and our earlier 10 substeps, 2.0x cheaper on six seed-3 cuts draped
    # together, with the same settle times (0.5-2 s), stretch p95 (1.012-1.046 against
    # 1.011-1.044), no vertex in the body and 98.5-100% at rest when started again (docs/garments.md)
    substeps: int = 5
    iterations: int = 4  # Style3D's non-linear iterations per substep
    linear_iterations: int = 5  # its conjugate-gradient iterations per non-linear iteration
    density: float = 0.2  # kg/m^2
    stretch_ke: tuple = (100.0, 100.0, 10.0)  # Style3D's anisotropic stretch (warp, weft, shear)
    bend_ke: tuple = (2e-5, 1e-5, 5e-6)  # and bending
    particle_radius: float = 0.004  # m: the cloth's thickness for contacts
    contact_ke: float = 1000.0  # N/m: at 10 (newton's example) a sleeveless dress hanging on its straps sank through the shoulders
    contact_kd: float = 1e-5
    friction: float = 0.2
    air_damping: float = 2.0  # 1/s: the velocities decay by exp(-air_damping * t) (air drag; Style3D has none)
    settle_speed: float = 0.02  # m/s
    settle_fraction: float = 0.985
    min_seconds: float = 0.5
    max_seconds: float = 3.0

    def as_dict(self):
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data, where="drape settings"):
        """The settings :meth:`as_dict` wrote (a garment.yaml's ``cloth.config.drape``), every
        key known, of its type and within :data:`SETTINGS_RANGES`; ``where`` (the file and key)
        prefixes errors."""
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: expected a mapping of keys, got {quote(data)}")
        known = [f.name for f in fields(cls)]
        unknown = [str(k) for k in data if k not in known]
        if unknown:
            raise ConfigError(f"{where}: unknown keys {quote(', '.join(unknown))[1:-1]} (known: {', '.join(known)})")
        values = {key: _setting(key, value, f"{where}: key {key!r}") for key, value in data.items()}
        settings = cls(**values)
        steps = settings.max_seconds * settings.fps * settings.substeps
        if steps > MAX_SOLVER_STEPS:
            raise ConfigError(f"{where}: max_seconds {settings.max_seconds:g} x fps {settings.fps} x substeps "
                              f"{settings.substeps} is {steps:,.0f} solver steps, more than a drape may take "
                              f"({MAX_SOLVER_STEPS:,})")
        return settings


#: ``(low, high)`` of every setting (each about 10-100x its default either way; a triple's
#: range applies to each of its numbers). fps, substeps and iterations are integers.
SETTINGS_RANGES = {
    "fps": (10, 1000), "substeps": (1, 100), "iterations": (1, 100), "linear_iterations": (1, 100),
    "density": (0.01, 10.0),
    "stretch_ke": (0.0, 1e6), "bend_ke": (0.0, 1.0), "particle_radius": (1e-4, 0.05), "contact_ke": (0.0, 1e7),
    "contact_kd": (0.0, 1e3), "friction": (0.0, 10.0), "air_damping": (0.0, 100.0), "settle_speed": (0.0, 10.0),
    "settle_fraction": (0.0, 1.0), "min_seconds": (0.0, 60.0), "max_seconds": (0.1, 60.0),
}
#: Most solver steps (``max_seconds * fps * substeps``) of one drape: the default takes 900.
MAX_SOLVER_STEPS = 100_000
_INTEGER_SETTINGS = ("fps", "substeps", "iterations", "linear_iterations")
_TRIPLE_SETTINGS = ("stretch_ke", "bend_ke")


def _setting(key, value, where):
    """One setting of :meth:`DrapeSettings.from_dict`, type- and range-checked."""
    low, high = SETTINGS_RANGES[key]
    if key in _TRIPLE_SETTINGS:
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise ConfigError(f"{where}: expected a list of three numbers, got {quote(value)}")
        return tuple(_setting_number(v, low, high, f"{where}[{k}]", float) for k, v in enumerate(value))
    return _setting_number(value, low, high, where, int if key in _INTEGER_SETTINGS else float)


def _setting_number(value, low, high, where, kind):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (kind is int and not isinstance(value, int)):
        raise ConfigError(f"{where}: expected {'an integer' if kind is int else 'a number'}, got {quote(value)}")
    if not low <= value <= high:  # NaN fails too
        raise ConfigError(f"{where}: {value!r} is outside the allowed range [{low:g}, {high:g}]")
    return kind(value)


def drape_key(vertices, faces, pattern, pinned, body_vertices, body_faces, settings):
    """sha256 of everything a drape depends on (the cache key)."""
    digest = hashlib.sha256()
    for array in (vertices, faces, pattern, pinned, body_vertices, body_faces):
        array = np.ascontiguousarray(array)
        digest.update(f"{array.dtype.str}{array.shape}".encode())
        digest.update(array.tobytes())
    digest.update(json.dumps({"settings": settings.as_dict(), "engine": engine_version(),
                              "cache": CACHE_VERSION}, sort_keys=True).encode())
    return digest.hexdigest()


def drape_cache_dir():
    return cache_dir() / "drape"


def simulate(vertices, faces, pattern, pinned, body_vertices, body_faces, settings=DrapeSettings(), log=None):
    """Drape the cloth; returns ``(vertices (V, 3) float64, report dict)``.

    Parameters
    ----------
    vertices : (V, 3) float64
        The sewn garment around the body, metres, +Y up (the start of the simulation).
    faces : (F, 3) int64
    pattern : (F, 3, 2) float64
        Flat panel coordinates of each face corner (the rest shape).
    pinned : (P,) int64
        Vertices held where they are (a skirt's or a pant's waist), possibly none.
    body_vertices, body_faces
        The body, a static collider.
    """
    scene = Scene((Cloth(np.asarray(vertices, np.float64), np.asarray(faces, np.int64),
                         np.asarray(pattern, np.float64), np.asarray(pinned, np.int64)),),
                  np.asarray(body_vertices, np.float64), np.asarray(body_faces, np.int64))
    ((draped,),), (report,) = simulate_scenes([scene], settings, log)
    return draped, report


def drape(vertices, faces, pattern, pinned, body_vertices, body_faces, settings=DrapeSettings(), log=None):
    """:func:`simulate`, cached by content; the report says whether it came from the cache
    (``cache``: ``hit``, ``miss``, or ``not written`` when the cache folder cannot be written).
    A cache entry that fails :func:`check_entry` is simulated again and replaced, with a line."""

    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    pattern = np.asarray(pattern, dtype=np.float64)
    pinned = np.asarray(pinned, dtype=np.int64)
    say = log or _stderr
    key = drape_key(vertices, faces, pattern, pinned, body_vertices, body_faces, settings)
    path = drape_cache_dir() / f"{key}.npz"
    if path.exists():
        try:
            draped, report = check_entry(path, key, len(vertices), faces, pattern, settings)
            return draped, dict(report, cache="hit", cache_key=key)
        except LgnprepError as error:
            say(f"{error}: simulated again and replaced")
    draped, report = simulate(vertices, faces, pattern, pinned, body_vertices, body_faces, settings, log)
    return draped, dict(report, cache=_store(path, key, draped, faces, report, say), cache_key=key)


def _store(path, key, draped, faces, report, say):
    """Write a cache entry: ``"miss"``, or ``"not written"`` (said once per folder) when it cannot be."""
    try:
        with atomic_path(path) as tmp, open(tmp, "wb") as handle:
            np.savez(handle, **entry_arrays(key, draped, faces, report))
    except OSError as error:
        if path.parent not in _UNWRITABLE:
            _UNWRITABLE.add(path.parent)
            say(f"{path.parent}: the drape cache cannot be written ({error.strerror or error}): drapes are kept "
                "but not cached (LGNPREP_CACHE_DIR names another folder)")
        return "not written"
    return "miss"


def drape_batch(items, settings=DrapeSettings(), log=None):
    """:func:`drape` of several cloths at once, each on its own body, in one model
    (:func:`~lgnprep.garments.engine.simulate_scenes`: a cloth frozen when it settles, the model's
    kernel launches shared). ``items``: ``[(vertices, faces, pattern, pinned, body_vertices,
    body_faces), ...]``; returns ``[(vertices, report), ...]`` in their order. One item is
    :func:`drape` itself. The cache keys of a batch name its companions too (they share the
    linear solve): the batch is read from the cache only when every one of its entries is
    there and sound, else simulated whole again."""
    if len(items) == 1:
        return [drape(*items[0], settings=settings, log=log)]
    say = log or _stderr
    items = [(np.asarray(v, np.float64), np.asarray(f, np.int64), np.asarray(p, np.float64),
              np.asarray(n, np.int64), np.asarray(bv, np.float64), np.asarray(bf, np.int64))
             for v, f, p, n, bv, bf in items]
    own = [drape_key(*item, settings) for item in items]
    batch = hashlib.sha256(("batch:" + ",".join(own)).encode()).hexdigest()
    keys = [hashlib.sha256(f"{batch}:{k}:{key}".encode()).hexdigest() for k, key in enumerate(own)]
    paths = [drape_cache_dir() / f"{key}.npz" for key in keys]
    if all(path.exists() for path in paths):
        try:
            hits = []
            for item, key, path in zip(items, keys, paths):
                draped, report = check_entry(path, key, len(item[0]), item[1], item[2], settings)
                hits.append((draped, dict(report, cache="hit", cache_key=key)))
            return hits
        except LgnprepError as error:
            say(f"{error}: the batch simulated again and replaced")
    scenes = [Scene((Cloth(v, f, p, n),), bv, bf) for v, f, p, n, bv, bf in items]
    draped, reports = simulate_scenes(scenes, settings, log)
    results = []
    for (vertices,), report, item, key, path in zip(draped, reports, items, keys, paths):
        report = dict(report, batch=len(items))
        results.append((vertices, dict(report, cache=_store(path, key, vertices, item[1], report, say), cache_key=key)))
    return results


#: Cache folders found unwritable in this process (each is warned about once).
_UNWRITABLE = set()
#: The median edge stretch against the pattern a cached drape may have: a drape keeps cloth
#: within a few per cent of its pattern (:data:`lgnprep.garments.cloth.LIMITS`), an entry
#: widened or shrunk beyond this is not one.
ENTRY_STRETCH = (0.8, 1.25)
#: Longest report (JSON bytes) a cache entry may hold.
MAX_REPORT_BYTES = 2**16
#: The report of :func:`simulate`: each key and the type of its value.
REPORT_TYPES = {
    "engine": str, "device": str, "settled": bool, "simulated_seconds": float, "settled_fraction": float,
    "speed_at_stop_m_s": dict, "wall_seconds": float, "setup_seconds": float,
    "seconds_per_simulated_second": float, "pinned_vertices": int, "seam_edges": int, "settings": dict,
}
#: Optional keys of a cached report (``batch``: the cloths draped together in its model).
OPTIONAL_REPORT_TYPES = {"batch": int}


def _stderr(message):
    print(message, file=sys.stderr, flush=True)


def _entry_digest(key, draped, report_bytes):
    digest = hashlib.sha256(key.encode())
    digest.update(f"{draped.dtype.str}{draped.shape}".encode())
    digest.update(np.ascontiguousarray(draped).tobytes())
    digest.update(report_bytes)
    return digest.hexdigest()


def entry_arrays(key, draped, faces, report):
    """What a cache entry holds: the drape, its report (JSON as bytes), the key, the cloth's face
    count and the sha256 of the key, the drape and the report."""
    draped = np.ascontiguousarray(draped, dtype=np.float64)
    report_bytes = json.dumps(report, sort_keys=True).encode()
    return {"vertices": draped, "report": np.frombuffer(report_bytes, np.uint8), "key": np.array(key),
            "face_count": np.array(len(faces), np.int64), "digest": np.array(_entry_digest(key, draped, report_bytes))}


def check_entry(path, key, count, faces, pattern, settings):
    """``(vertices (count, 3) float64, report)`` of the cache entry ``path``, or an error naming what
    is wrong with it: unreadable or of another format, arrays of the wrong shape or type, another
    key or face count, non-finite positions, a digest that does not match, a report of the
    wrong types or settings, or edges stretched beyond :data:`ENTRY_STRETCH` of the pattern."""

    def refused(reason):
        return LgnprepError(f"{path}: drape cache entry refused ({reason})")

    try:
        entry = read_npz(path, {"vertices": ("f", (count, 3)), "report": ("u", ((2, MAX_REPORT_BYTES),)),
                                "key": ("U", ()), "face_count": ("iu", ()), "digest": ("U", ())})
    except LgnprepError as error:
        raise refused(str(error).removeprefix(f"{path}: ")) from None
    draped, report_bytes = entry["vertices"].astype(np.float64), entry["report"].astype(np.uint8).tobytes()
    if str(entry["key"]) != key or int(entry["face_count"]) != len(faces):
        raise refused(f"written for key {quote(str(entry['key']))[:20]}... and {int(entry['face_count'])} faces, "
                      f"expected this key and {len(faces)} faces")
    if not np.isfinite(draped).all():
        raise refused("NaN or infinite positions")
    if str(entry["digest"]) != _entry_digest(key, draped, report_bytes):
        raise refused("its sha256 does not match its content: changed after it was written")
    try:
        report = json.loads(report_bytes)
    except ValueError:
        raise refused("the report is not JSON") from None
    problem = _report_problem(report, settings)
    if problem:
        raise refused(problem)
    stretch = float(np.median(edge_stretch(draped, faces, pattern)))
    if not ENTRY_STRETCH[0] <= stretch <= ENTRY_STRETCH[1]:
        raise refused(f"its edges are {stretch:.2f} times the pattern's (median), a drape keeps them within "
                      f"{ENTRY_STRETCH[0]}-{ENTRY_STRETCH[1]}")
    return draped, report


def _report_problem(report, settings):
    """What is wrong with a cached report (:data:`REPORT_TYPES`), or None."""
    if not isinstance(report, dict):
        return f"the report is {type(report).__name__}, expected a mapping"
    for name, kind in REPORT_TYPES.items():
        value = report.get(name)
        number = kind in (int, float) and not isinstance(value, bool) and isinstance(value, kind if kind is int
                                                                                     else (int, float))
        if not (number if kind in (int, float) else isinstance(value, kind)):
            return f"report key {name!r}: expected {kind.__name__}, got {quote(value)}"
        if number and not math.isfinite(value):
            return f"report key {name!r}: {value!r} is not finite"
    for name, kind in OPTIONAL_REPORT_TYPES.items():
        if name in report and (isinstance(report[name], bool) or not isinstance(report[name], kind)
                               or not 1 <= report[name] <= 10_000):
            return f"report key {name!r}: expected a count, got {quote(report[name])}"
    if not 0 <= report["settled_fraction"] <= 1:
        return f"report key 'settled_fraction': {report['settled_fraction']!r} outside [0, 1]"
    if report["settings"] != settings.as_dict():
        return "the report's settings are not the drape's"
    return None


def cached_keys():
    """Keys of the drapes in the cache (for tests and the cache's size)."""
    folder = drape_cache_dir()
    return sorted(p.stem for p in Path(folder).glob("*.npz")) if folder.exists() else []
