"""All fields of one open garment mesh behind one object."""

from functools import cached_property

from lgnprep.conventions import GIF_DELTA, W_H
from lgnprep.geometry._validate import as_mesh
from lgnprep.geometry.gif import gif, gif_level_set, open_region
from lgnprep.geometry.sdf import signed_distance
from lgnprep.geometry.watertight import watertight
from lgnprep.geometry.winding import Winding


class GarmentField:
    """Fields of one garment: W, occupancy, ground-truth SDF and GIF at any points.

    The watertight surface is computed once, on first use, and reused by every SDF query.

    Parameters
    ----------
    vertices : (V, 3) float
        Garment vertices in metres.
    faces : (F, 3) int
        Garment triangles.
    resolution : int
        Grid resolution of the watertight remesh.
    w_h, delta : float
        GIF constants of SPEC.md.
    exact : bool
        Exact winding numbers everywhere (slower).
    """

    def __init__(self, vertices, faces, resolution=256, w_h=W_H, delta=GIF_DELTA, exact=False):
        self.vertices, self.faces = as_mesh(vertices, faces)
        self.resolution = int(resolution)
        self.w_h = float(w_h)
        self.delta = float(delta)
        self.exact = bool(exact)

    @cached_property
    def _watertight(self):
        return watertight(
            self.vertices, self.faces, resolution=self.resolution, exact=self.exact,
            return_info=True,
        )

    @property
    def watertight_mesh(self):
        """``(vertices (V', 3) float64, faces (F', 3) int64)`` of the closed surface W = 0.5."""
        vertices, faces, _ = self._watertight
        return vertices, faces

    @property
    def watertight_info(self):
        """:class:`~lgnprep.geometry.watertight.WatertightInfo` of the remesh."""
        return self._watertight[2]

    @cached_property
    def _winding(self):
        return Winding(self.vertices, self.faces, self.exact)

    def winding(self, points, exact=None, accuracy=Winding.ACCURACY, reorder=True):
        """Winding number ``(N,) float64`` at ``points (N, 3)`` (:class:`~lgnprep.geometry.winding.Winding`:
        its fast-winding hierarchy is built once per garment; ``reorder``: see there)."""
        return self._winding(points, exact, accuracy, reorder)

    def occupancy(self, points):
        """Winding occupancy ``W - 0.5``, ``(N,) float64``."""
        return self.winding(points) - 0.5

    def open_region(self, points):
        """``h' = W (W - w_h)``, ``(N,) float64``."""
        return open_region(self.winding(points), self.w_h)

    def gif(self, points, reorder=True):
        """Garment Indication Field, ``(N,) uint8``; ``reorder=False`` for points already in a
        coherent order (the pixels of an image, row by row): the same values, queried faster."""
        return gif(self.winding(points, reorder=reorder), self.w_h, self.delta)

    def sdf(self, points):
        """Ground-truth signed distance to the watertight surface, negative inside, ``(N,)``."""
        vertices, faces = self.watertight_mesh
        return signed_distance(vertices, faces, points)

    def gif_level_set(self, padding, resolution):
        """The GIF's 0.5 level set on a grid over the garment's bounds padded by ``padding``
        metres: ``(vertices (V, 3) float64, faces (F, 3) int64)`` (:func:`~lgnprep.geometry.gif.gif_level_set`,
        refined coarse to fine: the dense grid's mesh)."""
        bounds = (self.vertices.min(axis=0) - padding, self.vertices.max(axis=0) + padding)
        return gif_level_set(self.winding, bounds, resolution, self.w_h, self.delta, mesh=(self.vertices, self.faces))
