"""The cloth engine's kernels compiled once, before the drape workers start.

warp compiles a module of kernels on its first launch in a process and caches it on disk
(``warp.config.kernel_cache_dir``). On a fresh machine every drape worker would compile the same
dozen modules of newton at once, each on its own core: about 115 s of one core each, twice over
on 2 workers (docs/garments.md, "The first run"). :func:`start` instead compiles them in one
process of their own, on two threads, while the main process builds the anny body model on one
and the workers then cut their first garments (half a minute before their first drape): their
drapes load the kernels from the cache. :func:`Warming.wait` reaps it and says how it went. The warm-up is only an optimisation: if it fails, the workers compile what they need
themselves, as before, and the run goes on (the reason is logged).
"""

import hashlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: newton's modules of kernels that a drape loads (newton 1.8), the slowest first (seconds to
#: compile on this project's 2-core machine: 30, 10, 9, 9, 6, 5, 5, 4, 3, 2, 1). A module missing
#: from another newton is skipped; a module left out here is compiled by the tiny drape after it.
DRAPE_MODULES = (
    "newton._src.geometry.kernels",
    "newton._src.geometry.bvh",
    "newton._src.solvers.style3d.builder",
    "newton._src.solvers.style3d.collision.kernels",
    "newton._src.solvers.style3d.collision.bvh.kernels",
    "newton._src.solvers.style3d.kernels",
    "newton._src.solvers.style3d.linear_solver",
    "newton._src.sim.collide",
    "newton._src.utils.mesh",
    "newton._src.geometry.narrow_phase",
    "newton._src.geometry.inertia",
)


def _marker(kernel_cache):
    """The file that says a warm-up of these versions finished in ``kernel_cache``."""
    from lgnprep.garments.engine import engine_version

    key = hashlib.sha256(("\n".join((engine_version(), sys.version, *DRAPE_MODULES))).encode()).hexdigest()[:16]
    return Path(kernel_cache) / f"lgnprep-warm-{key}"


def kernel_cache_dir():
    """warp's kernel cache folder (warp started quietly), or None without warp."""
    from lgnprep.body.anny_body import quiet_warp

    wp = quiet_warp()
    return None if wp is None else wp.config.kernel_cache_dir


def sheet(size=0.2, cells=6, height=0.0):
    """``(vertices, faces, pattern)``: a flat square of cloth at ``height`` (y up), normals +y,
    its pattern its own (z, x) coordinates (counter-clockwise in the flat)."""
    ticks = np.linspace(-size / 2, size / 2, cells + 1)
    x, z = np.meshgrid(ticks, ticks, indexing="ij")
    vertices = np.stack([x.ravel(), np.full(x.size, height), z.ravel()], axis=1)
    index = np.arange(x.size).reshape(cells + 1, cells + 1)
    a, b, c, d = index[:-1, :-1].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, c, b], 1), np.stack([a, d, c], 1)])
    return vertices, faces, vertices[faces][..., [2, 0]]


def slab(top):
    """``(vertices, faces)``: a closed box 0.4 x 0.1 x 0.4 m whose top face is at ``top``."""
    import trimesh

    box = trimesh.creation.box(extents=(0.4, 0.1, 0.4))
    return np.asarray(box.vertices) + [0.0, top - 0.05, 0.0], np.asarray(box.faces, np.int64)


def _tiny_drape():
    """A sheet falling onto a slab for a few frames: every kernel a drape launches, the
    procedural modules included (newton makes some per collision pipeline)."""
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.engine import Cloth, Scene, simulate_scenes

    vertices, faces, pattern = sheet(height=0.01)
    body, body_faces = slab(0.0)
    scene = Scene((Cloth(vertices, faces, pattern, np.zeros(0, np.int64)),), body, body_faces)
    simulate_scenes([scene], DrapeSettings(min_seconds=5 / 60, max_seconds=5 / 60))


def warm_up(threads=2):
    """Compile (or load from the cache) every module of :data:`DRAPE_MODULES` on ``threads``
    threads, then run a tiny drape for the rest; write the marker. Returns the seconds taken."""
    import importlib
    from concurrent.futures import ThreadPoolExecutor

    from lgnprep.garments.engine import import_engine

    start = time.perf_counter()
    wp, _, _ = import_engine()
    names = []
    for name in DRAPE_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            continue
        names.append(name)

    def load(name):
        try:
            wp.load_module(name, device="cpu", max_workers=0)
        except RuntimeError:  # no kernels in it in this newton: nothing to compile
            pass

    with ThreadPoolExecutor(max(1, int(threads))) as pool:
        list(pool.map(load, names))
    _tiny_drape()
    marker = _marker(wp.config.kernel_cache_dir)
    marker.write_text("the cloth kernels of lgnprep's drapes are compiled in this folder\n")
    return time.perf_counter() - start


class Warming:
    """A warm-up running in a process of its own (:func:`start`)."""

    def __init__(self, process, output, errors):
        self.process, self.output, self.errors = process, output, errors

    def finished(self, log=print):
        """True, after :meth:`wait`, once the process has ended; False while it runs."""
        if self.process.poll() is None:
            return False
        self.wait(log)
        return True

    def wait(self, log=print):
        """Wait for it to finish; log how long it took, or why it failed (the workers then
        compile the kernels themselves)."""
        from lgnprep.run.progress import Progress

        if self.process.poll() is None:
            with Progress(1, "kernels", log, name="the cloth engine's kernels") as progress:
                progress.working(lambda: ["compiling the cloth engine's kernels (once; warp caches them)"])
                self.process.wait()
        texts = []
        for handle in (self.output, self.errors):
            handle.seek(0)
            texts.append(handle.read().decode(errors="replace"))
            handle.close()
        output, errors = texts
        if self.process.returncode:
            tail = " ".join(errors.strip().splitlines()[-1:])[-300:]
            log(f"  the cloth kernels' warm-up failed (exit {self.process.returncode}: {tail}); "
                "each worker compiles them itself")
        else:
            log(f"  the cloth engine's kernels were compiled in {output.strip()} s, in a process of their own")


def start(threads=2):
    """Start :func:`warm_up` in a process of its own when warp's kernel cache has no marker of
    it; returns a :class:`Warming`, or None when there is nothing to do (or no warp)."""
    try:
        folder = kernel_cache_dir()
        if folder is None or _marker(folder).exists():
            return None
    except Exception:  # noqa: BLE001 - no engine: the drape itself says what to install
        return None
    output, errors = tempfile.TemporaryFile(), tempfile.TemporaryFile()
    process = subprocess.Popen([sys.executable, "-m", "lgnprep.garments.warm", str(int(threads))],
                               stdin=subprocess.DEVNULL, stdout=output, stderr=errors,
                               env=dict(os.environ, PYTHONUNBUFFERED="1"))
    return Warming(process, output, errors)


if __name__ == "__main__":
    print(f"{warm_up(int(sys.argv[1]) if len(sys.argv) > 1 else 2):.0f}")
