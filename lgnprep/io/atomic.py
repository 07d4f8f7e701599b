"""Atomic file output: write to a temporary name beside the target, then rename.

The one writer of every file a stage writes (meshes, shards, configs, checkpoints, pictures,
``report.html``): an interrupted run never leaves a half-written file under its final name.
"""

import contextlib
import errno
import os
from pathlib import Path

from lgnprep.errors import LgnprepError


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically.

    On an exception the temporary file is removed and ``path`` keeps its old content (or stays
    absent), so an interrupted run never leaves a half-written output under the final name.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as error:
        if error.errno in (errno.ENOSPC, errno.EDQUOT) and error.filename is None:
            raise OSError(error.errno, os.strerror(error.errno), str(path)) from error  # name the file
        raise
    finally:
        if tmp.exists():
            tmp.unlink()


@contextlib.contextmanager
def atomic_folder(folder):
    """Yield an empty temporary folder beside ``folder``; on success it replaces ``folder``.

    On an exception the temporary folder is removed and ``folder`` is left as it was.
    """
    import shutil

    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.with_name(f".{folder.name}.tmp-{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        yield tmp
        if folder.is_symlink():  # replace the link itself, never what it points to
            folder.unlink()
        elif folder.exists():
            shutil.rmtree(folder)
        os.replace(tmp, folder)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def remove_folder(folder):
    """Remove ``folder`` (a symlink: the link itself, never what it points to); nothing if absent."""
    import shutil

    folder = Path(folder)
    if folder.is_symlink():
        folder.unlink()
    elif folder.exists():
        shutil.rmtree(folder)


def write_text(path, text):
    """Write ``text`` to ``path`` atomically; returns ``path``."""
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)
    return Path(path)


def write_bytes(path, data):
    """Write ``data`` to ``path`` atomically; returns ``path``."""
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)
    return Path(path)


def write_png(path, image):
    """Write an ``(H, W)`` or ``(H, W, 3)`` uint8 array as a PNG, atomically (Pillow)."""
    from PIL import Image

    with atomic_path(path) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")
    return Path(path)


def list_folders(root, marker, what):
    """Sorted folders ``root/<name>/`` holding ``marker``; errors name ``root`` and ``what``."""

    root = Path(root)
    if not root.is_dir():
        raise LgnprepError(f"{root}: no such folder (expected {what} folders <id>/{marker} in it)")
    # hidden entries (an interrupted run's ``.<id>.tmp-<pid>/``) are never items
    folders = sorted(p.parent for p in root.glob(f"*/{marker}") if not p.parent.name.startswith("."))
    if not folders:
        raise LgnprepError(f"{root}: no {what}s (expected <id>/{marker} folders)")
    return folders
