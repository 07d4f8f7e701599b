"""Exceptions raised at lgnprep's public boundary.

Every error lgnprep raises on purpose is an :class:`LgnprepError`; its message names the file
(or item) and what is wrong, in one line. The command line prints it and exits with status 2.
"""


class LgnprepError(Exception):
    """Base class of every error lgnprep raises on purpose."""


class MeshError(LgnprepError, ValueError):
    """A mesh file or array is unusable; the message names the file and what is wrong."""


class GeometryError(LgnprepError, ValueError):
    """An argument of a geometry function is out of its domain (shape, range, resolution)."""


class ConfigError(LgnprepError, ValueError):
    """A config file or flag is invalid; the message names the file, the section and the key."""


class ShardError(LgnprepError):
    """An HDF5 shard is unreadable or damaged; the message names the file and the dataset."""
