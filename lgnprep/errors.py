"""Exceptions raised at lgnprep's public boundary."""


class LgnprepError(Exception):
    """Base class of every error lgnprep raises on purpose."""


class MeshError(LgnprepError, ValueError):
    """A mesh file or array is unusable; the message names the file and what is wrong."""
