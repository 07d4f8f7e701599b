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


#: Samples per pixel of the framebuffer pyrender renders into (it asks for 4, hard-coded).
_SAMPLES = {"value": 4}


def set_samples(renderer, samples):
    """Render the next images of ``renderer`` (an OffscreenRenderer) with ``samples`` samples per
    pixel: 0 takes one sample at every pixel centre (the camera model's rays: what the masks,
    depths and normal maps are defined by, and 2-4x cheaper in software), 4 is pyrender's
    anti-aliasing (kept for the RGB image). pyrender 0.1.45 fixes 4 in its framebuffer set-up:
    its storage call is wrapped once, and the framebuffer is made again when the count changes.
    """
    import pyrender.renderer as module

    if not getattr(module, "_lgnprep_samples", False):
        original = module.glRenderbufferStorageMultisample

        def storage(target, _samples, internal_format, width, height):
            return original(target, _SAMPLES["value"], internal_format, width, height)

        module.glRenderbufferStorageMultisample = storage
        module._lgnprep_samples = True
    if getattr(renderer, "_lgnprep_samples", None) != samples:
        _SAMPLES["value"] = samples
        inner = renderer._renderer
        if inner._main_fb is not None:
            inner._delete_main_framebuffer()
        renderer._lgnprep_samples = samples
