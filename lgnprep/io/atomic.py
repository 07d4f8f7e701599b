"""Atomic file output: write to a temporary name beside the target, then rename.

The one writer of every file a stage writes (meshes, shards, configs, checkpoints, pictures,
``report.html``): an interrupted run never leaves a half-written file under its final name.
"""

import contextlib
import errno
import os
from pathlib import Path

from lgnprep.errors import LgnprepError
from lgnprep.io.safety import is_regular_file, read_yaml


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


def check_replaceable(folder, record):
    """Refuse to replace ``folder`` unless lgnprep wrote it.

    Parameters
    ----------
    folder : path
        An item folder about to be replaced or removed (a garment, an outfit).
    record : str
        The file that marks it as lgnprep's (``"garment.yaml"``, ``"outfit.json"``): a regular
        file in it whose ``id`` is the folder's name.

    Raises
    ------
    LgnprepError
        ``folder`` is something else (a file, or a folder without its record), named.

    Notes
    -----
    An absent folder and a symlink pass: a link is replaced as a link, and what it points to is
    never touched.
    """
    folder = Path(folder)
    if folder.is_symlink() or not folder.exists():
        return
    if not folder.is_dir():
        raise LgnprepError(f"{folder}: exists and is not a folder; lgnprep replaces only folders it wrote "
                           f"(move it away or choose another --out)")
    if _recorded_id(folder / record) != folder.name:
        raise LgnprepError(f"{folder}: exists and is not a folder lgnprep wrote (no {record} with id "
                           f"{folder.name!r}); refused to replace it: move it away or choose another --out")


def _recorded_id(path):
    """The ``id`` a record file (YAML or JSON) names, or None if it is missing or unreadable."""
    if path.is_symlink() or not is_regular_file(path):
        return None
    try:
        meta = read_yaml(path, path.name)
    except LgnprepError:
        return None
    return meta.get("id") if isinstance(meta, dict) else None


@contextlib.contextmanager
def atomic_folder(folder, record):
    """Yield an empty temporary folder beside ``folder``; on success it replaces ``folder``.

    On an exception the temporary folder is removed and ``folder`` is left as it was. An
    existing ``folder`` is replaced only if lgnprep wrote it (:func:`check_replaceable` with
    ``record``); checked before the work and again before the replacement.
    """
    import shutil

    folder = Path(folder)
    check_replaceable(folder, record)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.with_name(f".{folder.name}.tmp-{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        yield tmp
        remove_folder(folder, record)
        os.replace(tmp, folder)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def remove_folder(folder, record):
    """Remove ``folder`` (a symlink: the link itself, never what it points to); nothing if absent.
    Anything lgnprep did not write is refused (:func:`check_replaceable` with ``record``)."""
    import shutil

    folder = Path(folder)
    check_replaceable(folder, record)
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
