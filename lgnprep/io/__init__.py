"""Reading and validating input files."""

from lgnprep.io.mesh import LoadedMesh, load_mesh

__all__ = ["LoadedMesh", "load_mesh"]
