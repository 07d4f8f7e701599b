"""Files from strangers: the one confinement rule for paths read from data files, safe YAML and
JSON reading, short quotes of untrusted values, and the clean-up of temporary leftovers.

Every path lgnprep reads out of a data file (``outfit.json``, ``garment.yaml``, ``.mhclo``, a
manifest) goes through :func:`confined`: it must be relative, without ``..``, and, once every
symlink is resolved, still lie inside the folder of the file that named it. A name that becomes a
file or folder name (a garment id, an outfit id, an ``obj_file``) goes through
:func:`safe_component`: one plain path component, refused otherwise. Nothing here ever rewrites
a bad value into a good one: a refusal is a one-line :class:`~lgnprep.errors.LgnprepError`
naming the file and the key (docs/reliability.md).
"""

import errno
import os
import re
import stat
import time
from pathlib import Path

import yaml

from lgnprep.errors import LgnprepError

#: A config or metadata file larger than this is refused before it is parsed.
MAX_TEXT_BYTES = 4 * 2**20
#: Characters of an untrusted value quoted in an error message.
QUOTE_CHARS = 80
#: A safe name: letters, digits, ``_ - . + =``, not starting with a dot, at most 128 characters.
#: Both patterns are used with ``fullmatch``: ``match`` with ``$`` lets a trailing newline through.
_SAFE_NAME = re.compile(r"[A-Za-z0-9_+=-][A-Za-z0-9_.+=-]{0,127}")
#: Temporary names of :mod:`lgnprep.io.atomic`: ``.<name>.tmp-<pid>[<suffix>]``.
_TEMP_NAME = re.compile(r"\..+\.tmp-(\d+)(\.[^.]*)?")


def quote(value, limit=QUOTE_CHARS):
    """``repr(value)`` cut to ``limit`` characters (an untrusted value can be megabytes long)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text):,} characters)"


def safe_component(name, source, key="name"):
    """``name`` as one plain path component (a file or folder name), or an error naming
    ``source`` (the file it came from) and ``key``."""
    if not isinstance(name, str) or not _SAFE_NAME.fullmatch(name):
        raise LgnprepError(f"{source}: {key} {quote(name)} is not a plain name (expected letters, digits and "
                           "_ - . + = only, not starting with a dot: no path, no '..')")
    return name


def confined(folder, relative, source, key="path"):
    """The path ``relative`` names inside ``folder``, resolved; an error naming ``source`` and
    ``key`` if it is absolute, holds ``..``, or leads (through a symlink) out of ``folder``."""
    folder = Path(folder)
    if not isinstance(relative, str) or not relative or "\0" in relative:
        raise LgnprepError(f"{source}: {key} {quote(relative)}: expected a file name inside {folder}")
    candidate = Path(relative)
    if candidate.is_absolute() or ".." in candidate.parts or relative.startswith("~"):
        raise LgnprepError(f"{source}: {key} {quote(relative)} leaves its folder (absolute or '..' paths "
                           f"are refused: files must lie inside {folder})")
    root = folder.resolve()
    resolved = (root / candidate).resolve()
    if resolved != root and root not in resolved.parents:
        raise LgnprepError(f"{source}: {key} {quote(relative)} is a symlink out of its folder {folder} "
                           f"(to {resolved}): refused")
    return resolved


def inside(folder, path):
    """True if ``path`` (resolved, symlinks followed) lies inside ``folder``."""
    root, resolved = Path(folder).resolve(), Path(path).resolve()
    return resolved == root or root in resolved.parents


def within_parent(folder, what):
    """``folder``, or an error naming it if its real path (every symlink resolved) lies outside
    its parent: an item folder (``what``: ``"outfit"``, ``"garment"``) that links elsewhere is
    never read."""
    folder = Path(folder)
    if not inside(folder.parent, folder):
        raise LgnprepError(f"{folder}: the {what} folder is a symlink out of {folder.parent} (to "
                           f"{folder.resolve()}): refused")
    return folder


def is_regular_file(path):
    """True for a regular file (not a device, a FIFO or a folder), symlinks followed."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return False


def read_text(path, what="file", limit=MAX_TEXT_BYTES):
    """The text of a regular file of at most ``limit`` bytes, or an error naming it."""
    path = Path(path)
    if not path.exists():
        raise LgnprepError(f"{path}: no such {what}")
    if not is_regular_file(path):
        raise LgnprepError(f"{path}: not a regular file ({_article(what)} {what} must be one)")
    size = path.stat().st_size
    if size > limit:
        raise LgnprepError(f"{path}: {size:,} bytes, more than {_article(what)} {what} may hold ({limit:,}): refused")
    return path.read_text(errors="replace")


def _article(noun):
    """``"an"`` before a vowel (``an outfit.json``), else ``"a"`` (``a YAML file``, ``a .mhclo file``)."""
    return "an" if noun[:1].lower() in "aeiou" else "a"


class _NoAliasLoader(yaml.SafeLoader):
    """PyYAML's safe loader without anchors and aliases (a few nested aliases expand to gigabytes:
    the "billion laughs"); nothing lgnprep writes or ships uses them."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.YAMLError(f"line {event.start_mark.line + 1}: YAML alias *{event.anchor[:40]} "
                                 "refused (lgnprep's files use no anchors or aliases)")
        return super().compose_node(parent, index)


def load_yaml(text, source):
    """Parse YAML text with aliases refused; an error names ``source`` and quotes at most a short
    part of the parser's message."""
    try:
        return yaml.load(text, Loader=_NoAliasLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as error:
        message = " ".join(str(error).split())
        raise LgnprepError(f"{source}: not valid YAML ({message[:200]})") from None


def read_yaml(path, what="YAML file", limit=MAX_TEXT_BYTES):
    """A YAML file, size-capped and without aliases (:func:`load_yaml`)."""
    return load_yaml(read_text(path, what, limit), path)


def remove_stale_temps(folder, log=None, started=None):
    """Remove the temporary files and folders that a killed run of lgnprep left in ``folder``
    (``.<name>.tmp-<pid>``): those older than this process whose process is gone. Returns their
    names; ``log`` gets one line when there were any."""
    import shutil

    folder = Path(folder)
    if not folder.is_dir():
        return []
    started = started if started is not None else _process_start()
    removed = []
    for entry in sorted(folder.iterdir()):
        match = _TEMP_NAME.fullmatch(entry.name)
        if not match or entry.is_symlink():
            continue
        pid = int(match.group(1))
        if _alive(pid) or entry.lstat().st_mtime >= started:
            continue
        if entry.is_dir():
            shutil.rmtree(entry)
        else:
            entry.unlink()
        removed.append(entry.name)
    if removed and log:
        log(f"{folder}: removed {len(removed)} temporary leftover{'s' if len(removed) > 1 else ''} of an "
            f"interrupted run ({', '.join(removed[:3])}{', ...' if len(removed) > 3 else ''})")
    return removed


def _alive(pid):
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _process_start():
    """When this process started (seconds since the epoch)."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        boot = next(float(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                    if line.startswith("btime"))
        return boot + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, StopIteration):
        return time.time() - time.process_time()


def no_space(error):
    """True if ``error`` is a full disk (or quota)."""
    return isinstance(error, OSError) and error.errno in (errno.ENOSPC, errno.EDQUOT)
