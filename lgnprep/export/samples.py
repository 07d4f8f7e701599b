"""The label pickle of one layer in one view, in the official frame.

A layer's samples are drawn once, in lgnprep's frame, from its geometry alone (the layer and
its seed key: a pickle the official layout shares across outfits must not depend on the
outfit), then every view rotates them into the ``CALLIBS`` frame and adds uniform points drawn
in that frame's box. Counts and scales are those of ``sample_fields`` (SPEC.md):

* ``surface_pts``, ``nmls``: ``surface_count`` area-uniform points on the layer's SDF zero set
  (the body mesh; a garment's watertight remesh) and their normals;
* ``P``, ``sdf``: those points perturbed by ``N(0, sigma)``, then ``surface_count / uniform_ratio``
  uniform points in the frame's box; the layer's SDF there, clipped to ``(-SDF_LIMIT, SDF_LIMIT)``;
* garments also: ``ind_surface_pts``, ``ind_nmls``: ``gif_count`` points on the GIF's 0.5 level
  set with normals pointing out of the GIF = 1 region; ``ind_P``: those perturbed by
  ``N(0, sigma)``, uniform points at 1:``uniform_ratio`` and ``boundary_count`` points along the
  boundary edges perturbed by ``N(0, boundary_sigma)``; ``ind_sdf``: the signed distance to the
  level set, negative where the GIF is 1 (the official target is ``ind_sdf < 0``);
  ``ind_edges (E, 3)``: points on the boundary edges (the loader transposes it to ``(3, E)``,
  the shape its ``query`` takes).
"""

from dataclasses import dataclass

import igl
import numpy as np

from lgnprep.export.layout import FRAME_HIGH, FRAME_LOW, SDF_LIMIT
from lgnprep.fields.sample import gif_values
from lgnprep.geometry.garment import GarmentField
from lgnprep.geometry.gif import open_region
from lgnprep.geometry.sampling import area_sample, boundary_sample
from lgnprep.geometry.sdf import signed_distance

F32 = np.float32


@dataclass
class Frame:
    """lgnprep's frame -> the official one for one view: ``p' = rotation (p - center) + offset``."""

    rotation: np.ndarray  # (3, 3): rows = the view camera's right, up and backward axes
    center: np.ndarray  # (3,) the body's bounding-box centre
    offset: np.ndarray  # (3,) where that centre goes (the image centre)

    def forward(self, points):
        return (points - self.center) @ self.rotation.T + self.offset

    def backward(self, points):
        return (points - self.offset) @ self.rotation + self.center

    def as_dict(self):
        return {"rotation": self.rotation.tolist(), "center": self.center.tolist(), "offset": self.offset.tolist()}


def _uniform(rng, count, frame):
    """``count`` uniform points in the official box, in lgnprep's frame."""
    return frame.backward(FRAME_LOW + (FRAME_HIGH - FRAME_LOW) * rng.random((count, 3)))


class LayerSamples:
    """The view-independent samples of one layer (``garment=False``: the body)."""

    def __init__(self, vertices, faces, garment, config, rng):
        self.config = config
        self.garment = garment
        if garment:
            self.field = GarmentField(vertices, faces, resolution=config.remesh_resolution, w_h=config.w_h,
                                      delta=config.delta)
            self.zero_set = self.field.watertight_mesh
        else:
            self.zero_set = (vertices, faces)
        self.surface, self.normals = area_sample(*self.zero_set, config.surface_count, rng)
        self.near = self.surface + rng.normal(0.0, config.sigma, self.surface.shape)
        self.near_sdf = signed_distance(*self.zero_set, self.near)
        if not garment:
            return
        self.level = self.field.gif_level_set(config.gif_padding, config.gif_resolution)
        self.ind_surface, self.ind_normals = area_sample(*self.level, config.gif_count, rng)
        self.ind_normals *= self._outward_sign()
        edges = boundary_sample(vertices, faces, config.boundary_count, rng)
        self.edges = edges
        self.ind_near = np.concatenate([
            self.ind_surface + rng.normal(0.0, config.sigma, self.ind_surface.shape),
            edges + rng.normal(0.0, config.boundary_sigma, edges.shape)])
        self.ind_near_sdf = self._gif_distance(self.ind_near)

    def _outward_sign(self):
        """+1 if the level set's normals point out of the GIF = 1 region (where ``h' - delta`` falls)."""
        step = 1e-3
        probe = self.ind_surface[:256]
        normals = self.ind_normals[:256]
        ahead = open_region(self.field.winding(probe + step * normals), self.field.w_h)
        behind = open_region(self.field.winding(probe - step * normals), self.field.w_h)
        return 1.0 if np.mean(ahead < behind) >= 0.5 else -1.0

    def _gif_distance(self, points):
        """Distance to the GIF's 0.5 level set, negative where the GIF is 1."""
        squared, _, _ = igl.point_mesh_squared_distance(points, *self.level)
        inside = gif_values(self.field, points) == 1
        return np.where(inside, -1.0, 1.0) * np.sqrt(np.asarray(squared))

    def pickle(self, frame, rng):
        """The layer's label dict in ``frame`` (float32 arrays) and how many SDF values were clipped."""
        n_uniform = self.config.surface_count // self.config.uniform_ratio
        uniform = _uniform(rng, n_uniform, frame)
        sdf = np.concatenate([self.near_sdf, signed_distance(*self.zero_set, uniform)])
        clipped = int(np.count_nonzero(np.abs(sdf) > SDF_LIMIT))
        rotate = frame.rotation.T
        data = {
            "surface_pts": frame.forward(self.surface).astype(F32),
            "nmls": (self.normals @ rotate).astype(F32),
            "P": frame.forward(np.concatenate([self.near, uniform])).astype(F32),
            "sdf": np.clip(sdf, -SDF_LIMIT, SDF_LIMIT).astype(F32),
        }
        if self.garment:
            gif_uniform = _uniform(rng, self.config.gif_count // self.config.uniform_ratio, frame)
            ind_points = np.concatenate([self.ind_near, gif_uniform])
            data.update({
                "ind_surface_pts": frame.forward(self.ind_surface).astype(F32),
                "ind_nmls": (self.ind_normals @ rotate).astype(F32),
                "ind_P": frame.forward(ind_points).astype(F32),
                "ind_sdf": np.concatenate([self.ind_near_sdf, self._gif_distance(gif_uniform)]).astype(F32),
                "ind_edges": frame.forward(self.edges).astype(F32),
            })
        return data, clipped, len(sdf)
