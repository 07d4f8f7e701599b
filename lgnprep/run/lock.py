"""One run per output folder: a lock file that names its holder.

Two runs writing into one ``--out`` at once overwrite each other's files, and the first run's
"wrote" line is stale. A stage command therefore holds ``OUT/.lgnprep.lock`` while it runs
(:func:`out_lock`; a stage whose files never meet another's, like ``sample-fields`` and
``render-views`` in one shards folder, holds a lock of its own name): a second run is refused
with one line naming the holder (its pid, host, command and start time). The lock is an
advisory ``flock`` on that file, so the kernel releases it when the holder dies, however it
dies: the lock of a killed run is stale, and the next run takes it over with a line saying so.
The file is hidden, so no stage lists it as an item.
"""

import contextlib
import fcntl
import json
import os
import socket
import time
from pathlib import Path

from lgnprep.errors import LgnprepError
from lgnprep.io.safety import quote

#: The lock file's name inside the output folder.
LOCK_NAME = ".lgnprep.lock"
#: Bytes of a lock file read to name its holder (a stranger's file can be of any size).
_HOLDER_BYTES = 4096


@contextlib.contextmanager
def out_lock(folder, command, log=None, name=None):
    """Hold the lock of output folder ``folder`` (created if absent) for the ``with`` block.

    Parameters
    ----------
    folder : path
        The output folder (``--out``).
    command : str
        What holds it, as a second run's refusal names it (``"lgnprep sample-fields"``).
    log : callable, optional
        Gets one line when the lock of a run that is gone is taken over.
    name : str, optional
        The lock's own name (``OUT/.lgnprep-<name>.lock``) for a stage that may share its
        folder with another one running at once; by default the folder's one lock.

    Raises
    ------
    LgnprepError
        Another live run holds the lock (the message names it), or the folder or its lock file
        cannot be created.
    """
    folder = Path(folder)
    path = folder / (LOCK_NAME if name is None else f".lgnprep-{name}.lock")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise LgnprepError(f"{folder}: cannot be used as an output folder ({error.strerror})") from None
    descriptor = _acquire(path, folder)
    try:
        previous = _holder_text(descriptor)
        if previous and log:
            log(f"{path}: took over the lock of a run that is gone ({previous})")
        record = {"pid": os.getpid(), "host": socket.gethostname(), "command": str(command),
                  "started": time.strftime("%Y-%m-%d %H:%M:%S")}
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, json.dumps(record).encode(), 0)
        yield path
    finally:
        # unlinked while still held: a run waiting on this inode re-checks the path and retries
        with contextlib.suppress(OSError):
            if _same_file(descriptor, path):
                path.unlink()
        os.close(descriptor)


def _acquire(path, folder):
    """An open descriptor of ``path`` holding its exclusive flock."""
    while True:
        try:
            descriptor = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as error:
            raise LgnprepError(f"{path}: cannot create the lock file of output folder {folder} "
                               f"({error.strerror})") from None
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder_text(descriptor) or "holder unknown"
            os.close(descriptor)
            raise LgnprepError(f"{folder}: in use by another run ({holder}); wait until it ends, or write "
                               f"to another --out (lock file {path})") from None
        if _same_file(descriptor, path):
            return descriptor
        os.close(descriptor)  # the holder removed the file as we opened it: lock the new one


def _same_file(descriptor, path):
    """True if ``path`` still names the file open as ``descriptor``."""
    try:
        mine, named = os.fstat(descriptor), os.lstat(path)
    except OSError:
        return False
    return (mine.st_dev, mine.st_ino) == (named.st_dev, named.st_ino)


def _holder_text(descriptor):
    """The holder a lock file names, as ``pid N on HOST, COMMAND, since TIME``; ``""`` if empty."""
    data = os.pread(descriptor, _HOLDER_BYTES, 0)
    if not data:
        return ""
    try:
        record = json.loads(data)
        return (f"pid {int(record['pid'])} on {quote(str(record['host']), 40)}, "
                f"{quote(str(record['command']), 60)}, since {quote(str(record['started']), 30)}")
    except (ValueError, TypeError, KeyError):
        return f"unreadable lock record {quote(data[:60])}"
