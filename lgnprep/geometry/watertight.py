"""Watertight surface of an open garment: marching cubes of its winding occupancy ``W - 0.5``.

A dense ``256^3`` grid costs about 8 s of winding numbers per garment. Instead the grid is
refined like an octree: winding numbers are evaluated on a coarse grid, and only cells that
the level set may cross are split, down to the fine grid. A cell may hold the level set if its
corner values straddle 0.5, or if it touches a triangle of the garment (the winding number
jumps by 1 across the cloth, so thin features that no corner sees are still found), or if its
corners come closer to 0.5 than the field varies across it (a smooth cap bulging into the
cell between its corners). Marching
cubes then runs on the fine cells alone, with the same corner values a dense grid would have,
so the surface equals the dense one wherever the refinement found every crossing cell
(``tests/geometry/test_watertight.py`` checks it against the dense grid).
"""

from dataclasses import dataclass, field

import igl
import manifold3d
import numpy as np
import trimesh

from lgnprep.errors import GeometryError, MeshError
from lgnprep.geometry._validate import as_mesh
from lgnprep.geometry.topology import face_components, mesh_topology
from lgnprep.geometry.winding import Winding, winding_number

#: Corner order of a cube expected by libigl's sparse marching cubes (checked against its
#: dense variant in the tests).
CUBE_CORNERS = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
    dtype=np.int64,
)
_NEIGHBOURS = np.stack(
    np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij"), axis=-1
).reshape(-1, 3)


@dataclass
class Grid:
    """A regular grid of ``shape`` nodes spaced ``spacing`` apart, starting at ``origin``."""

    origin: np.ndarray  # (3,) float64
    spacing: float
    shape: tuple  # (nx, ny, nz) nodes

    def node_key(self, nodes):
        """Linear index ``x + nx (y + ny z)`` of integer node coordinates ``(..., 3)``."""
        nx, ny, _ = self.shape
        return nodes[..., 0] + nx * (nodes[..., 1] + ny * nodes[..., 2])

    def node_position(self, keys):
        """Positions ``(N, 3) float64`` of nodes given by linear index."""
        nx, ny, _ = self.shape
        nodes = np.stack([keys % nx, (keys // nx) % ny, keys // (nx * ny)], axis=1)
        return self.origin + nodes * self.spacing

    def positions(self):
        """All node positions, x fastest, ``(nx ny nz, 3) float64``."""
        return self.node_position(np.arange(np.prod(self.shape), dtype=np.int64))


@dataclass
class WatertightInfo:
    """How :func:`watertight` got its surface."""

    grid: Grid
    evaluations: int  # winding numbers computed
    dense_evaluations: int  # what a dense grid would have computed
    cells: int  # fine cells handed to marching cubes
    dropped_components: list = field(default_factory=list)  # volumes (m^3) of dropped slivers


def make_grid(vertices, resolution, block, padding):
    """Grid over the mesh's bounds padded by ``padding`` (fraction of the longest side).

    ``resolution`` nodes span the longest padded side; the node count along every axis is
    rounded up to ``k * block + 1`` so the coarse grid of cell size ``block`` tiles it exactly.
    """
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    extent = hi - lo
    longest = float(extent.max())
    if longest <= 0:
        raise MeshError("mesh has zero extent")
    padded = extent + 2 * padding * longest
    spacing = float(padded.max()) / (resolution - 1)
    cells = np.ceil(padded / spacing - 1e-9).astype(np.int64)
    cells = -(-cells // block) * block
    origin = (lo + hi) / 2 - cells * spacing / 2
    return Grid(origin=origin, spacing=spacing, shape=tuple(int(c) + 1 for c in cells))


def _small_triangles(vertices, faces, max_edge):
    """Corners ``(F', 3, 3)`` of the mesh's triangles split until no edge exceeds ``max_edge``."""
    tri = trimesh.Trimesh(vertices, faces, process=False)
    if tri.edges_unique_length.max() > max_edge:
        vertices, faces = trimesh.remesh.subdivide_to_size(vertices, faces, max_edge=max_edge)
    return vertices[faces]


def _cells_touching_triangles(corners, grid, size, n_cells):
    """Mask ``(prod(n_cells),) bool`` of the cells of ``size`` fine cells that overlap the
    bounding box of some triangle (``corners (F, 3, 3)``, edges shorter than a cell; indexed
    ``x + nx (y + ny z)``)."""
    corners = (corners - grid.origin) / (grid.spacing * size)  # in cell units
    lo = np.clip(np.floor(corners.min(axis=1)).astype(np.int64), 0, n_cells - 1)
    hi = np.clip(np.floor(corners.max(axis=1)).astype(np.int64), 0, n_cells - 1)
    mask = np.zeros(int(np.prod(n_cells)), dtype=bool)
    for offset in CUBE_CORNERS:  # triangles are smaller than a cell: at most 2 cells per axis
        cell = np.minimum(lo + offset, hi)
        mask[cell[:, 0] + n_cells[0] * (cell[:, 1] + n_cells[1] * cell[:, 2])] = True
    return mask


class _WindingCache:
    """Winding numbers at fine-grid nodes, computed once each (a dense array over the grid's
    nodes: a lookup, no sorting)."""

    def __init__(self, vertices, faces, grid, exact):
        self.winding = Winding(vertices, faces, exact)
        self.grid = grid
        size = int(np.prod(grid.shape))
        self.known = np.zeros(size, dtype=bool)
        self.values = np.empty(size, dtype=np.float64)
        self.evaluations = 0

    def __call__(self, keys):
        """Winding numbers at node keys (any shape, repeats allowed)."""
        missing = keys[~self.known[keys]]
        if len(missing):
            wanted = np.zeros_like(self.known)
            wanted[missing] = True
            new = np.flatnonzero(wanted)  # sorted, unique: grid order, coherent for the tree
            self.values[new] = self.winding(self.grid.node_position(new), reorder=False)
            self.known[new] = True
            self.evaluations += len(new)
        return self.values[keys]


def _cells_of(keys, n_cells):
    return np.stack([keys % n_cells[0], (keys // n_cells[0]) % n_cells[1], keys // (n_cells[0] * n_cells[1])],
                    axis=1)


def _occupancy_field(w):
    """Marching-cubes field ``0.5 - W``: negative inside, never exactly 0 (strict signs)."""
    f = 0.5 - w
    f[f == 0] = -np.finfo(np.float64).tiny
    return f


def sparse_crossing_cells(vertices, faces, grid, block, exact=False, dilate_above=2):
    """Fine cells whose corners straddle ``W = 0.5``, found by coarse-to-fine refinement.

    Kept cells of size above ``dilate_above`` fine cells are grown by one cell before they are
    split, so a smooth level set that enters a coarse cell between its corners is not lost.

    Returns
    -------
    cells : (M, 3) int64
        Integer origin node of each crossing fine cell.
    corner_values : (M, 8) float64
        ``0.5 - W`` at the cells' corners, in :data:`CUBE_CORNERS` order.
    evaluations : int
        Winding numbers computed.
    """
    cache = _WindingCache(vertices, faces, grid, exact)
    # triangles smaller than the smallest cell tested (2 fine cells), split once for every level
    small = _small_triangles(vertices, faces, 0.9 * 2 * grid.spacing)
    node_cells = np.array(grid.shape) - 1
    size = block
    n_cells = node_cells // size
    cells = _cells_of(np.arange(int(np.prod(n_cells)), dtype=np.int64), n_cells)
    while True:
        corner_nodes = (cells[:, None, :] + CUBE_CORNERS[None]) * size  # (M, 8, 3)
        values = _occupancy_field(cache(grid.node_key(corner_nodes)))  # (M, 8)
        low, high = values.min(axis=1), values.max(axis=1)
        straddle = (low < 0) & (high > 0)
        if size == 1:
            return cells[straddle], values[straddle], cache.evaluations
        cell_key = cells[:, 0] + n_cells[0] * (cells[:, 1] + n_cells[1] * cells[:, 2])
        touching = _cells_touching_triangles(small, grid, size, n_cells)[cell_key]
        # A level set can dip into a cell between its corners (the flat dome of a cap over an
        # opening): keep cells whose corners come closer to 0.5 than W varies across them.
        near = np.abs(values).min(axis=1) <= high - low
        keep = cells[straddle | near | touching]
        if size > dilate_above:
            grown = (keep[:, None, :] + _NEIGHBOURS[None]).reshape(-1, 3)
            grown = grown[((grown >= 0) & (grown < n_cells)).all(axis=1)]
            mask = np.zeros(int(np.prod(n_cells)), dtype=bool)
            mask[grown[:, 0] + n_cells[0] * (grown[:, 1] + n_cells[1] * grown[:, 2])] = True
            keep = _cells_of(np.flatnonzero(mask), n_cells)
        size //= 2
        n_cells = node_cells // size
        cells = (keep[:, None, :] * 2 + CUBE_CORNERS[None]).reshape(-1, 3)


def dense_crossing_cells(vertices, faces, grid, exact=False):
    """The same as :func:`sparse_crossing_cells` on a dense grid: the naive reference."""
    w = winding_number(vertices, faces, grid.positions(), exact=exact)
    f = _occupancy_field(w).reshape(grid.shape[::-1]).transpose(2, 1, 0)  # (nx, ny, nz)
    nx, ny, nz = grid.shape
    axes = [np.arange(n - 1) for n in (nx, ny, nz)]
    cells = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    corners = cells[:, None, :] + CUBE_CORNERS[None]
    values = f[corners[..., 0], corners[..., 1], corners[..., 2]]
    straddle = (values.min(axis=1) < 0) & (values.max(axis=1) > 0)
    return cells[straddle], values[straddle], int(np.prod(grid.shape))


def _marching_cubes(grid, cells, values):
    """Zero level set over the given fine cells.

    Returns
    -------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    edge_ends : (V, 2, 3) float64
        The grid edge each vertex lies on (its two end nodes).
    """
    keys = grid.node_key(cells[:, None, :] + CUBE_CORNERS[None])  # (M, 8)
    unique, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    cube_index = inverse.reshape(keys.shape).astype(np.int64)
    node_values = values.reshape(-1)[first]
    positions = grid.node_position(unique)
    verts, tris, edge_to_vertex = igl.marching_cubes(node_values, positions, cube_index, 0.0)
    edge_keys = np.fromiter(edge_to_vertex.keys(), dtype=np.int64, count=len(edge_to_vertex))
    vertex_ids = np.fromiter(edge_to_vertex.values(), dtype=np.int64, count=len(edge_to_vertex))
    edge_ends = np.empty((len(verts), 2, 3))
    edge_ends[vertex_ids, 0] = positions[edge_keys & 0xFFFFFFFF]
    edge_ends[vertex_ids, 1] = positions[edge_keys >> 32]
    return np.asarray(verts, dtype=np.float64), np.asarray(tris, dtype=np.int64), edge_ends


def snap_to_cloth(mc_vertices, edge_ends, vertices, faces, margin=1e-3):
    """Move marching-cubes vertices whose grid edge crosses the cloth onto the cloth.

    Across the cloth W jumps by 1, so linear interpolation of the corner values puts the
    surface anywhere along the edge (up to half a cell off). Where the edge meets a garment
    triangle, the true crossing of W = 0.5 is that intersection: the vertex is moved there,
    along its own edge (kept ``margin`` of the edge length away from its ends, so no edge
    collapses). Vertices of the smooth caps over openings are left where interpolation put them.

    Parameters
    ----------
    mc_vertices : (V, 3) float64
    edge_ends : (V, 2, 3) float64
    vertices : (N, 3) float64
    faces : (F, 3) int64
        The garment.

    Returns
    -------
    snapped : (V, 3) float64
    moved : (V,) bool
    """
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    start, end = edge_ends[:, 0], edge_ends[:, 1]
    span = end - start
    length = np.linalg.norm(span, axis=1)
    direction = span / length[:, None]
    cloth = trimesh.Trimesh(vertices, faces, process=False)
    _, ray_index, tri_index = RayMeshIntersector(cloth).intersects_location(
        start, direction, multiple_hits=True
    )
    # Exact float64 ray parameter on the hit triangle's plane (embree works in float32).
    a = vertices[faces[tri_index, 0]]
    normal = np.cross(vertices[faces[tri_index, 1]] - a, vertices[faces[tri_index, 2]] - a)
    denominator = np.einsum("ij,ij->i", direction[ray_index], normal)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.einsum("ij,ij->i", a - start[ray_index], normal) / denominator / length[ray_index]
    current = np.einsum("ij,ij->i", mc_vertices[ray_index] - start[ray_index], direction[ray_index])
    valid = np.isfinite(t) & (t >= 0) & (t <= 1)
    ray_index, t, current = ray_index[valid], t[valid], current[valid] / length[ray_index[valid]]
    # The hit nearest to the interpolated position wins when an edge meets several sheets.
    order = np.lexsort((np.abs(t - current), ray_index))
    ray_index, t = ray_index[order], t[order]
    first = np.unique(ray_index, return_index=True)[1]
    ray_index, t = ray_index[first], np.clip(t[first], margin, 1 - margin)
    snapped = mc_vertices.copy()
    snapped[ray_index] = start[ray_index] + t[:, None] * span[ray_index]
    moved = np.zeros(len(mc_vertices), dtype=bool)
    moved[ray_index] = True
    return snapped, moved


def _signed_volumes(vertices, faces, labels):
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    per_face = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    return np.bincount(labels, weights=per_face)


def is_manifold(vertices, faces):
    """manifold3d's verdict: the mesh is a closed, oriented 2-manifold (``(bool, status)``)."""
    mesh = manifold3d.Mesh64(
        vert_properties=np.ascontiguousarray(vertices, dtype=np.float64),
        tri_verts=np.ascontiguousarray(faces, dtype=np.uint64),
    )
    status = manifold3d.Manifold(mesh).status()
    return status == manifold3d.Error.NoError, str(status)


def watertight(
    vertices,
    faces,
    resolution=256,
    padding=0.08,
    block=8,
    exact=False,
    min_component_fraction=0.01,
    dense=False,
    snap=True,
    return_info=False,
):
    """Closed, outward-oriented 2-manifold surface of an open mesh: ``W = 0.5``.

    Parameters
    ----------
    vertices : (V, 3) float
    faces : (F, 3) int
    resolution : int
        Grid nodes along the longest side of the padded bounds (cells are cubes).
    padding : float
        Margin around the mesh, as a fraction of its longest side.
    block : int
        Coarse cell size in fine cells (a power of two).
    exact : bool
        Exact winding numbers instead of libigl's fast ones.
    min_component_fraction : float
        Components whose volume is below this fraction of the largest one are slivers (tiny
        pockets at folds) and are dropped.
    dense : bool
        Evaluate every grid node (the slow reference the refinement must match).
    snap : bool
        Place vertices whose grid edge crosses the cloth exactly on the cloth
        (:func:`snap_to_cloth`) instead of where linear interpolation of the discontinuous W
        puts them (up to half a cell off).
    return_info : bool
        Also return a :class:`WatertightInfo`.

    Returns
    -------
    vertices : (V', 3) float64
    faces : (F', 3) int64
    info : WatertightInfo
        Only if ``return_info``.

    Raises
    ------
    MeshError
        If the level set is empty, reaches the grid's border, or the result is not a closed
        2-manifold according to manifold3d.
    """
    vertices, faces = as_mesh(vertices, faces)
    if block < 1 or block & (block - 1):
        raise GeometryError(f"block must be a power of two, got {block}")
    if resolution < 2 * block + 1:
        raise GeometryError(f"resolution must be at least {2 * block + 1}, got {resolution}")
    grid = make_grid(vertices, resolution, block, padding)
    if dense:
        cells, values, evaluations = dense_crossing_cells(vertices, faces, grid, exact)
    else:
        cells, values, evaluations = sparse_crossing_cells(vertices, faces, grid, block, exact)
    if len(cells) == 0:
        raise MeshError("the winding occupancy W - 0.5 has no zero level set: nothing is enclosed")
    if (cells.min() == 0) or (cells + 1 >= np.array(grid.shape) - 1).any():
        raise MeshError("the W = 0.5 surface reaches the grid border: increase padding")
    out_v, out_f, edge_ends = _marching_cubes(grid, cells, values)
    if snap:
        out_v, _ = snap_to_cloth(out_v, edge_ends, vertices, faces)
    labels = face_components(out_f)
    volumes = _signed_volumes(out_v, out_f, labels)
    keep = np.abs(volumes) >= min_component_fraction * np.abs(volumes).max()
    dropped = sorted(float(v) for v in np.abs(volumes[~keep]))
    out_f = out_f[keep[labels]]
    if _signed_volumes(out_v, out_f, np.zeros(len(out_f), dtype=np.int64)).sum() < 0:
        out_f = out_f[:, ::-1]
    out_v, out_f, _, _ = igl.remove_unreferenced(out_v, out_f)
    out_v = np.asarray(out_v, dtype=np.float64)
    out_f = np.ascontiguousarray(out_f, dtype=np.int64)
    manifold, status = is_manifold(out_v, out_f)  # closed, oriented, edge- and vertex-manifold
    if not manifold:
        topo = mesh_topology(out_f, len(out_v))  # for the message
        raise MeshError(
            f"marching cubes gave a surface that is not a closed 2-manifold ({status}, "
            f"{topo.boundary_edges} boundary edges, {topo.non_manifold_edges} non-manifold edges)"
        )
    if not return_info:
        return out_v, out_f
    info = WatertightInfo(
        grid=grid,
        evaluations=evaluations,
        dense_evaluations=int(np.prod(grid.shape)),
        cells=len(cells),
        dropped_components=dropped,
    )
    return out_v, out_f, info
