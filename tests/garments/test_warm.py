"""The cloth kernels compiled before the drape workers start (lgnprep.garments.warm): in a warp
kernel cache of its own, the warm-up leaves nothing for a drape to compile."""

import os
import subprocess
import sys

import pytest

pytest.importorskip("newton", reason="the cloth tests need newton (pip install -e '.[test]')")

#: A drape unlike the warm-up's: a sheet held at one corner on a body that moves under it.
OTHER_DRAPE = """
import numpy as np
from tests.garments.test_motion import _drape, _sheet, _slab
body, faces = _slab(0.0)
_drape(body - [0, 0.03, 0], body, faces, _sheet(height=0.005, cells=8), [0], 6)
"""


def test_after_the_warm_up_a_drape_compiles_nothing(tmp_path):
    cache = tmp_path / "warp"
    env = dict(os.environ, WARP_CACHE_PATH=str(cache))
    subprocess.run([sys.executable, "-m", "lgnprep.garments.warm", "2"], env=env, check=True, timeout=900)
    (version,) = [p for p in cache.iterdir() if p.is_dir()]
    compiled = sorted(p.name for p in version.iterdir() if p.is_dir())
    assert any(name.startswith("wp_newton._src.solvers.style3d.kernels_") for name in compiled), compiled
    assert [p.name for p in version.iterdir() if p.name.startswith("lgnprep-warm-")], "no marker written"
    subprocess.run([sys.executable, "-c", OTHER_DRAPE], env=env, check=True, timeout=900)
    after = sorted(p.name for p in version.iterdir() if p.is_dir())
    assert after == compiled, set(after) - set(compiled)


def test_a_marked_cache_is_not_warmed_again(tmp_path, monkeypatch):
    from lgnprep.garments import warm

    monkeypatch.setattr(warm, "kernel_cache_dir", lambda: str(tmp_path))
    warm._marker(tmp_path).write_text("done\n")
    assert warm.start() is None
    (tmp_path / warm._marker(tmp_path).name).unlink()
    warming = warm.start()
    assert warming is not None
    warming.process.kill()
    warming.process.wait()
    lines = []
    assert warming.finished(lines.append)
    assert "warm-up failed (exit -9" in lines[-1] and "each worker compiles them itself" in lines[-1]
