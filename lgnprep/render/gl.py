"""Choosing the headless OpenGL platform before anything imports OpenGL.

PyOpenGL reads ``PYOPENGL_PLATFORM`` once, at its first import, so the choice is made here and
every renderer imports pyrender only through :func:`pyrender_module`.

* ``egl`` (default): Mesa's EGL — llvmpipe (software) on a CPU machine, the GPU where there is
  one. Works with the PyOpenGL 3.1.0 that pyrender 0.1.45 pins.
* ``osmesa`` (fallback, or ``PYOPENGL_PLATFORM=osmesa``): needs ``libosmesa6`` and PyOpenGL >=
  3.1.7, which pyrender's pin forbids: install it after pyrender with
  ``pip install --no-deps 'PyOpenGL>=3.1.7'`` (pyrender works with it).
"""

import ctypes.util
import os

from lgnprep.errors import LgnprepError

DEBIAN_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"
OSMESA_PACKAGES = "libosmesa6"


def choose_platform():
    """The platform to use: ``$PYOPENGL_PLATFORM`` if set, else egl, else osmesa."""
    chosen = os.environ.get("PYOPENGL_PLATFORM")
    if chosen:
        return chosen
    if ctypes.util.find_library("EGL"):
        return "egl"
    if ctypes.util.find_library("OSMesa"):
        return "osmesa"
    raise LgnprepError(
        "no headless OpenGL found: install Mesa's EGL (apt-get install " + DEBIAN_PACKAGES
        + ") or OSMesa (apt-get install " + OSMESA_PACKAGES + ", then pip install --no-deps 'PyOpenGL>=3.1.7')"
    )


def pyrender_module():
    """Import pyrender with the headless platform chosen (once per process)."""
    platform = choose_platform()
    os.environ.setdefault("PYOPENGL_PLATFORM", platform)
    try:
        import pyrender
    except ImportError as error:
        raise LgnprepError(f"pyrender is not installed ({error}): pip install -e '.[render]'")
    return pyrender


def offscreen_renderer(width, height):
    """A pyrender OffscreenRenderer, or a clear error saying what to install."""
    pyrender = pyrender_module()
    try:
        return pyrender.OffscreenRenderer(width, height)
    except Exception as error:  # noqa: BLE001 - GL stacks fail in many ways; say what to do
        platform = os.environ.get("PYOPENGL_PLATFORM")
        hint = (f"apt-get install {DEBIAN_PACKAGES}, or run with PYOPENGL_PLATFORM=osmesa after "
                f"apt-get install {OSMESA_PACKAGES} and pip install --no-deps 'PyOpenGL>=3.1.7'")
        if platform == "osmesa":
            hint = f"apt-get install {OSMESA_PACKAGES} and pip install --no-deps 'PyOpenGL>=3.1.7'"
        raise LgnprepError(f"cannot open a headless OpenGL context with {platform!r} "
                           f"({type(error).__name__}: {error}): {hint}")
