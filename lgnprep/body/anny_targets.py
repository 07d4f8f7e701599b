"""A vectorized reader for anny's MakeHuman target files, used while anny builds its cache.

anny's first build reads 1,258 gzipped MakeHuman targets (lines ``vertex dx dy dz``, decimetres)
with ``anny.models.full_model.load_blend_shape``, which parses each line in Python and assigns it
to a torch tensor row by row: 93% of the first build's 288-407 s on this project's 2-core
machine (py-spy, 2026-12-21). :func:`read_target` reads the same file with one numpy parse and
gives the same tensor, bit for bit (tested against anny's own reader on real targets, and over
the whole cache: docs/body.md). :func:`fast_targets` puts it in anny's place for the duration of
a build and restores anny's reader after; with an anny whose reader no longer has the signature
this was written against, anny's own reader is kept.
"""

import contextlib
import gzip
import inspect
import io
import warnings

import numpy as np

from lgnprep.errors import LgnprepError

#: The signature of anny's reader that :func:`read_target` stands in for.
ANNY_SIGNATURE = ("filename", "vertices_count", "world_transformation", "dtype")


def parse_target(text, vertices_count, name):
    """The ``(vertices_count, 3)`` float64 offsets of one target file's text (bytes): each line
    ``index dx dy dz``; a vertex not listed is 0, and a vertex listed twice takes its last line,
    as anny's reader does. A line without exactly four numbers, or an index outside the mesh,
    raises an error naming ``name``."""
    offsets = np.zeros((vertices_count, 3), dtype=np.float64)
    if not text.strip():
        return offsets
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            rows = np.loadtxt(io.BytesIO(text), dtype=np.float64, ndmin=2)
    except (ValueError, UserWarning) as error:
        raise LgnprepError(f"{name}: not a MakeHuman target (lines 'index dx dy dz'): {error}")
    if rows.shape[1] != 4:
        raise LgnprepError(
            f"{name}: not a MakeHuman target: {rows.shape[1]} numbers a line, 4 expected"
        )
    index = rows[:, 0]
    if not np.all(np.isfinite(rows)) or np.any(index != np.round(index)):
        raise LgnprepError(f"{name}: not a MakeHuman target: a vertex index is not an integer")
    index = index.astype(np.int64)
    bad = (index < 0) | (index >= vertices_count)
    if bad.any():
        raise LgnprepError(
            f"{name}: vertex index {int(index[bad][0])} outside the mesh's {vertices_count}"
        )
    # the last line of a vertex listed twice wins, as when anny assigns line by line
    _, first_from_end = np.unique(index[::-1], return_index=True)
    last = len(index) - 1 - first_from_end
    offsets[index[last]] = rows[last, 1:]
    return offsets


def read_target(filename, vertices_count, world_transformation, dtype):
    """What ``anny.models.full_model.load_blend_shape`` returns for the same arguments: the
    target's offsets as a ``(vertices_count, 3)`` tensor of ``dtype``, mapped by anny's
    ``world_transformation`` (decimetres, Y up, to its metres, Z up)."""
    import torch

    with gzip.open(filename, "rb") as archive:
        text = archive.read()
    offsets = parse_target(text, vertices_count, str(filename))
    return world_transformation.apply(torch.from_numpy(offsets).to(dtype))


@contextlib.contextmanager
def fast_targets():
    """anny reads its targets with :func:`read_target` inside the block; its own reader is put
    back after. Yields whether the stand-in is in place (False when anny's reader has another
    signature than :data:`ANNY_SIGNATURE`, and is then kept)."""
    import anny.models.full_model as full_model

    original = getattr(full_model, "load_blend_shape", None)
    if original is None or tuple(inspect.signature(original).parameters) != ANNY_SIGNATURE:
        yield False
        return
    full_model.load_blend_shape = read_target
    try:
        yield True
    finally:
        full_model.load_blend_shape = original
