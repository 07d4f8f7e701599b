"""Reading ``.npy`` and ``.npz`` arrays that came from strangers.

A ``.npy`` header states the array's shape and dtype; numpy allocates what it claims before it
reads the data, so a 100-byte file claiming 10^12 elements ends in a MemoryError. Here every
array's header is read first (:func:`numpy.lib.format.read_magic`, ``read_array_header_*``) and
compared with what the caller expects, shape and dtype kind, before a byte of data is read.
Object arrays are never loaded (no pickles), structured dtypes are refused, and a damaged file
(a truncated or garbled zip, a short array) is one :class:`~lgnprep.errors.LgnprepError` naming
the file, the member and the cause.

An expected shape is a tuple with, per dimension, an exact length (``int``), an allowed range
``(low, high)``, or ``None`` (any length; the array's bytes are still bounded by
:data:`MAX_ARRAY_BYTES`).
"""

import zipfile
import zlib
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format

from lgnprep.errors import LgnprepError
from lgnprep.io.safety import is_regular_file, quote

#: Largest array read from a data file (1 GiB): a garment's arrays are a few megabytes.
MAX_ARRAY_BYTES = 2**30
#: Longest text item (in characters) of a ``U`` array, such as a bone label.
MAX_TEXT_ITEM = 256
#: What a damaged archive or array raises inside numpy and zipfile.
DAMAGED = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError,
           RuntimeError)
#: Words for the dtype kinds callers ask for.
KIND_NAMES = {"f": "float", "i": "integer", "u": "unsigned integer", "U": "text", "b": "boolean"}


def _kinds_text(kinds):
    return " or ".join(KIND_NAMES.get(kind, kind) for kind in kinds)


def _shape_text(shape):
    parts = [str(d) if isinstance(d, int) else "N" if d is None else f"{d[0]}..{d[1]}" for d in shape]
    return f"({', '.join(parts)}{',' if len(parts) == 1 else ''})"


def _header(handle, where):
    """``(shape, dtype)`` of the ``.npy`` stream ``handle``, its data not read."""
    version = npy_format.read_magic(handle)
    if version == (1, 0):
        shape, _, dtype = npy_format.read_array_header_1_0(handle)
    elif version == (2, 0):
        shape, _, dtype = npy_format.read_array_header_2_0(handle)
    else:
        raise LgnprepError(f"{where}: .npy format version {version} (expected 1.0 or 2.0)")
    return shape, dtype


def check_header(shape, dtype, kinds, expected, where):
    """Raise unless an array of ``shape`` and ``dtype`` (its header) is what ``expected`` and
    ``kinds`` (numpy dtype kinds, e.g. ``"iu"``) describe, and at most :data:`MAX_ARRAY_BYTES`."""
    described = f"{_shape_text(shape)} {dtype}"
    if dtype.hasobject or dtype.fields is not None:
        raise LgnprepError(f"{where}: a {'Python-object' if dtype.hasobject else 'structured'} array {described} "
                           f"is refused (expected {_kinds_text(kinds)} {_shape_text(expected)})")
    if dtype.kind not in kinds:
        raise LgnprepError(f"{where}: {described} holds {KIND_NAMES.get(dtype.kind, dtype.kind)} values, expected "
                           f"{_kinds_text(kinds)} {_shape_text(expected)}")
    if dtype.kind == "U" and dtype.itemsize > 4 * MAX_TEXT_ITEM:
        raise LgnprepError(f"{where}: text items of up to {dtype.itemsize // 4:,} characters, expected at most "
                           f"{MAX_TEXT_ITEM}")
    fits = len(shape) == len(expected) and all(
        d is None or (n == d if isinstance(d, int) else d[0] <= n <= d[1]) for n, d in zip(shape, expected))
    if not fits:
        raise LgnprepError(f"{where}: shape {described}, expected {_shape_text(expected)} (read from its header, "
                           "before the data)")
    size = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if size > MAX_ARRAY_BYTES:
        raise LgnprepError(f"{where}: {size:,} bytes, more than an array may hold ({MAX_ARRAY_BYTES:,})")


def _damaged(path, what, error):
    return LgnprepError(f"{path}: not a readable {what} ({type(error).__name__}: "
                        f"{' '.join(str(error).split())[:120]})")


def read_npy(path, kinds, shape):
    """The array of the ``.npy`` file ``path``, its header checked first (:func:`check_header`)."""
    path = Path(path)
    if not is_regular_file(path):
        raise LgnprepError(f"{path}: {'not a regular file' if path.exists() else 'missing'} (expected a .npy array)")
    try:
        with open(path, "rb") as handle:
            found, dtype = _header(handle, path)
            check_header(found, dtype, kinds, shape, path)
            handle.seek(0)  # read_array reads the header again
            return npy_format.read_array(handle, allow_pickle=False)
    except DAMAGED as error:
        raise _damaged(path, ".npy array", error) from None


def read_npz(path, members, optional=()):
    """The arrays of the ``.npz`` archive ``path`` as a dict: ``members`` maps each name to
    ``(kinds, shape)``; every one is required except those in ``optional``, and a member not
    listed is refused. Each header is checked before its data is read."""
    path = Path(path)
    if not is_regular_file(path):
        raise LgnprepError(f"{path}: {'not a regular file' if path.exists() else 'missing'} (expected a .npz archive)")
    arrays = {}
    try:
        with zipfile.ZipFile(path) as archive:
            names = {name[:-4] if name.endswith(".npy") else name: name for name in archive.namelist()}
            unknown = sorted(set(names) - set(members))
            if unknown:
                raise LgnprepError(f"{path}: unexpected arrays {quote(', '.join(unknown))[1:-1]} (expected "
                                   f"{', '.join(members)})")
            missing = [name for name in members if name not in names and name not in optional]
            if missing:
                raise LgnprepError(f"{path}: missing arrays {', '.join(missing)}")
            for name, member in names.items():
                kinds, shape = members[name]
                with archive.open(member) as handle:
                    found, dtype = _header(handle, f"{path}: array {name!r}")
                    check_header(found, dtype, kinds, shape, f"{path}: array {name!r}")
                with archive.open(member) as handle:
                    arrays[name] = npy_format.read_array(handle, allow_pickle=False)
    except DAMAGED as error:
        raise _damaged(path, ".npz archive", error) from None
    return arrays
