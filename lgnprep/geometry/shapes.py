"""Procedural meshes with known answers: an open tube, a sphere, a simple T-shirt.

They are the embedded default data of the demo and the analytic references of the tests.
"""

import igl
import numpy as np
import trimesh


def open_tube(radius=0.1, height=0.4, sections=64, rings=16):
    """A cylinder about +Y, centred at the origin, with its caps removed.

    Parameters
    ----------
    radius, height : float
        Metres.
    sections : int
        Vertices around each ring.
    rings : int
        Rings of vertices along the axis (at least 2).

    Returns
    -------
    vertices : (sections * rings, 3) float64
    faces : (2 * sections * (rings - 1), 3) int64
        Counter-clockwise seen from outside (normals point away from the axis).
    """
    angle = np.arange(sections) * 2 * np.pi / sections
    y = np.linspace(-height / 2, height / 2, rings)
    ring = np.stack([radius * np.cos(angle), np.zeros(sections), radius * np.sin(angle)], axis=1)
    vertices = (ring[None] + y[:, None, None] * np.array([0.0, 1.0, 0.0])).reshape(-1, 3)
    i = np.arange(sections)
    j = (i + 1) % sections
    faces = []
    for r in range(rings - 1):
        a, b = r * sections + i, r * sections + j  # lower ring
        c, d = a + sections, b + sections  # upper ring
        faces += [np.stack([a, c, b], axis=1), np.stack([b, c, d], axis=1)]
    return vertices, np.concatenate(faces).astype(np.int64)


def sphere(radius=0.2, subdivisions=4):
    """An icosphere at the origin, ``(vertices (V, 3) float64, faces (F, 3) int64)``."""
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


def _capsule_distance(points, a, b, radius, squash_z=1.0):
    scaled = points * np.array([1.0, 1.0, 1.0 / squash_z])
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    ab = b - a
    t = np.clip(((scaled - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(scaled - (a + t[:, None] * ab), axis=1) - radius


def _smooth_min(a, b, k):
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1 - h) + a * h - k * h * (1 - h)


def demo_tshirt(spacing=0.01, neck_y=1.495, waist_y=0.985, sleeve_x=0.345):
    """A short-sleeve T-shirt: an offset surface of a torso and arms, cut open by four planes.

    The implicit surface (a smooth union of a squashed vertical capsule and a horizontal arm
    capsule) is meshed by marching cubes, then cut above the neck, below the waist and beyond
    both sleeve ends, leaving four boundary loops. Up is +Y, the front is +Z, metres.

    Parameters
    ----------
    spacing : float
        Marching-cubes grid spacing, metres (edge lengths come out near it).
    neck_y, waist_y, sleeve_x : float
        Heights of the neck and waist cuts and half-width of the sleeve cuts, metres.

    Returns
    -------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    """
    # The grid is offset off round numbers so no node lands exactly on the surface (which
    # would give marching cubes zero-area triangles).
    lo = np.array([-0.65, 0.75, -0.2]) + np.array([0.313, 0.271, 0.227]) * spacing
    hi = np.array([0.65, 1.75, 0.2])
    shape = np.ceil((hi - lo) / spacing).astype(int) + 1
    axes = [lo[d] + spacing * np.arange(shape[d]) for d in range(3)]
    z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    grid = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)  # x fastest, as libigl expects
    torso = _capsule_distance(grid, [0.0, 1.0, 0.0], [0.0, 1.42, 0.0], 0.16, squash_z=0.62)
    arms = _capsule_distance(grid, [-0.5, 1.40, 0.0], [0.5, 1.40, 0.0], 0.065)
    field = _smooth_min(torso, arms, 0.06)
    vertices, faces, _ = igl.marching_cubes(field, grid, *shape, 0.0)
    mesh = trimesh.Trimesh(vertices, faces, process=True)
    if mesh.volume < 0:
        mesh.invert()
    for point, normal in [
        ([0.0, neck_y, 0.0], [0.0, -1.0, 0.0]),
        ([0.0, waist_y, 0.0], [0.0, 1.0, 0.0]),
        ([sleeve_x, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        ([-sleeve_x, 0.0, 0.0], [1.0, 0.0, 0.0]),
    ]:
        mesh = mesh.slice_plane(point, normal)
        mesh.merge_vertices()
    mesh.remove_unreferenced_vertices()
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


BUILTIN = {
    "tshirt": demo_tshirt,
    "tube": open_tube,
}
