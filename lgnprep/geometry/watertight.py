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
import numba
import numpy as np
import trimesh

from lgnprep.errors import GeometryError, MeshError
from lgnprep.geometry._validate import as_mesh
from lgnprep.geometry.rays import segment_hits
from lgnprep.geometry.topology import face_components, mesh_topology
from lgnprep.geometry.winding import Winding, winding_number

#: Corner order of a cube expected by libigl's sparse marching cubes (checked against its
#: dense variant in the tests).
CUBE_CORNERS = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
    dtype=np.int64,
)
_CORNERS = CUBE_CORNERS  # the compiled kernels' copy (a global array: frozen at compile time)
#: Cells are grown by this (in cell units) for the triangle-touching test, so that float64
#: rounding in the separating-axis test (about 1e-11 at 256 cells) never drops a cell a
#: triangle meets.
TOUCH_SLACK = 1e-6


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


# --- The refinement's bookkeeping, compiled (numba): one pass over the cells per level instead of
# a dozen numpy passes over (M, 8) arrays, on the same float64 values: the same cells, in the
# same order, as the numpy formulation it replaced (docs/speed.md; the refinement still equals
# the dense grid: tests/geometry/test_watertight.py).

@numba.njit(cache=True, nogil=True)
def _corner_key(cells, i, c, size, nx, ny):
    """Node key ``x + nx (y + ny z)`` of corner ``c`` (CUBE_CORNERS) of cell ``i`` of ``size``
    fine cells."""
    return ((cells[i, 0] + _CORNERS[c, 0]) * size
            + nx * ((cells[i, 1] + _CORNERS[c, 1]) * size + ny * (cells[i, 2] + _CORNERS[c, 2]) * size))


@numba.njit(cache=True, nogil=True)
def _axis_separates(ax, ay, az, v0, v1, v2, half):
    """The axis ``a`` separates the triangle (corners relative to the box centre) from the box."""
    p0 = ax * v0[0] + ay * v0[1] + az * v0[2]
    p1 = ax * v1[0] + ay * v1[1] + az * v1[2]
    p2 = ax * v2[0] + ay * v2[1] + az * v2[2]
    radius = half * (abs(ax) + abs(ay) + abs(az))
    return min(p0, p1, p2) > radius or max(p0, p1, p2) < -radius


@numba.njit(cache=True, nogil=True)
def _triangle_meets_box(tri, centre, half):
    """Separating-axis test of a triangle ``(3, 3)`` against the cube ``centre +- half``."""
    v0 = tri[0] - centre
    v1 = tri[1] - centre
    v2 = tri[2] - centre
    edges = (v1 - v0, v2 - v1, v0 - v2)
    for e in edges:  # the 9 cross products of the box axes with the triangle's edges
        if _axis_separates(0.0, -e[2], e[1], v0, v1, v2, half):
            return False
        if _axis_separates(e[2], 0.0, -e[0], v0, v1, v2, half):
            return False
        if _axis_separates(-e[1], e[0], 0.0, v0, v1, v2, half):
            return False
    e0, e1 = edges[0], edges[1]
    nx = e0[1] * e1[2] - e0[2] * e1[1]
    ny = e0[2] * e1[0] - e0[0] * e1[2]
    nz = e0[0] * e1[1] - e0[1] * e1[0]
    return not _axis_separates(nx, ny, nz, v0, v1, v2, half)  # the triangle's plane


@numba.njit(cache=True, nogil=True)
def _touching_mask(scaled, n0, n1, n2, slack):
    """Cells (of the level's size) that a triangle meets, triangles as corners ``scaled (F, 3, 3)``
    in that level's cell units; each cell grown by ``slack`` (rounding); ``x + n0 (y + n1 z)``."""
    mask = np.zeros(n0 * n1 * n2, dtype=np.bool_)
    limit = (n0 - 1, n1 - 1, n2 - 1)
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    centre = np.empty(3)
    for t in range(scaled.shape[0]):
        for a in range(3):
            low = min(scaled[t, 0, a], scaled[t, 1, a], scaled[t, 2, a]) - slack
            high = max(scaled[t, 0, a], scaled[t, 1, a], scaled[t, 2, a]) + slack
            lo[a] = min(max(np.int64(np.floor(low)), 0), limit[a])
            hi[a] = min(max(np.int64(np.floor(high)), 0), limit[a])
        for z in range(lo[2], hi[2] + 1):
            for y in range(lo[1], hi[1] + 1):
                for x in range(lo[0], hi[0] + 1):
                    key = x + n0 * (y + n1 * z)
                    if mask[key]:
                        continue
                    centre[0], centre[1], centre[2] = x + 0.5, y + 0.5, z + 0.5
                    if _triangle_meets_box(scaled[t], centre, 0.5 + slack):
                        mask[key] = True
    return mask


@numba.njit(cache=True, nogil=True)
def _unknown_corners(cells, size, nx, ny, known, wanted):
    """Mark in ``wanted`` the corner nodes of ``cells`` (of ``size`` fine cells) not yet
    ``known``; returns how many were marked."""
    count = 0
    for i in range(cells.shape[0]):
        for c in range(8):
            key = _corner_key(cells, i, c, size, nx, ny)
            if not known[key] and not wanted[key]:
                wanted[key] = True
                count += 1
    return count


@numba.njit(cache=True, nogil=True)
def _node_positions(keys, nx, ny, origin, spacing):
    out = np.empty((keys.shape[0], 3), dtype=np.float64)
    for i in range(keys.shape[0]):
        k = keys[i]
        out[i, 0] = origin[0] + (k % nx) * spacing
        out[i, 1] = origin[1] + ((k // nx) % ny) * spacing
        out[i, 2] = origin[2] + (k // (nx * ny)) * spacing
    return out


@numba.njit(cache=True, nogil=True)
def _corner_field(cells, size, nx, ny, field):
    """``(M, 8)`` field values at the corners of ``cells``, in CUBE_CORNERS order."""
    out = np.empty((cells.shape[0], 8), dtype=np.float64)
    for i in range(cells.shape[0]):
        for c in range(8):
            key = _corner_key(cells, i, c, size, nx, ny)
            out[i, c] = field[key]
    return out


@numba.njit(cache=True, nogil=True)
def _classify(values, cells, n0, n1, touching):
    """Per cell: 1 if its corners straddle 0 (strictly), 2 if it is kept without straddling
    (touches a triangle, or its corners come closer to 0 than the field varies across it)."""
    out = np.zeros(cells.shape[0], dtype=np.int8)
    for i in range(cells.shape[0]):
        low = values[i, 0]
        high = values[i, 0]
        nearest = abs(values[i, 0])
        for c in range(1, 8):
            v = values[i, c]
            low = min(low, v)
            high = max(high, v)
            nearest = min(nearest, abs(v))
        if low < 0 and high > 0:
            out[i] = 1
        elif nearest <= high - low or touching[cells[i, 0] + n0 * (cells[i, 1] + n1 * cells[i, 2])]:
            out[i] = 2
    return out


@numba.njit(cache=True, nogil=True)
def _straddling(values):
    """Per cell: some corner value ``(M, 8)`` is ``<= 0`` and some ``> 0`` (libigl's marching
    cubes classes; the occupancy field is never exactly 0, so for it this is a strict straddle)."""
    out = np.zeros(values.shape[0], dtype=np.bool_)
    for i in range(values.shape[0]):
        low = values[i, 0]
        high = values[i, 0]
        for c in range(1, 8):
            low = min(low, values[i, c])
            high = max(high, values[i, c])
        out[i] = low <= 0 and high > 0
    return out


@numba.njit(cache=True, nogil=True)
def _grown(cells, keep, n0, n1, n2):
    """The kept cells and their 26 neighbours inside the grid, as a mask over the level's cells."""
    mask = np.zeros(n0 * n1 * n2, dtype=np.bool_)
    for i in range(cells.shape[0]):
        if keep[i] == 0:
            continue
        for dz in range(-1, 2):
            z = cells[i, 2] + dz
            if z < 0 or z >= n2:
                continue
            for dy in range(-1, 2):
                y = cells[i, 1] + dy
                if y < 0 or y >= n1:
                    continue
                for dx in range(-1, 2):
                    x = cells[i, 0] + dx
                    if 0 <= x < n0:
                        mask[x + n0 * (y + n1 * z)] = True
    return mask


@numba.njit(cache=True, nogil=True)
def _children(parents):
    """The 8 half-size cells of each parent cell, in CUBE_CORNERS order."""
    out = np.empty((parents.shape[0] * 8, 3), dtype=np.int64)
    for i in range(parents.shape[0]):
        for c in range(8):
            for a in range(3):
                out[8 * i + c, a] = parents[i, a] * 2 + _CORNERS[c, a]
    return out


@numba.njit(cache=True, nogil=True)
def _cells_from_keys(keys, n0, n1):
    out = np.empty((keys.shape[0], 3), dtype=np.int64)
    for i in range(keys.shape[0]):
        out[i, 0] = keys[i] % n0
        out[i, 1] = (keys[i] // n0) % n1
        out[i, 2] = keys[i] // (n0 * n1)
    return out


@numba.njit(cache=True, nogil=True)
def _cube_indices(cells, nx, ny, index_of):
    """Corner node keys of the fine cells, numbered in sorted key order (libigl's sparse
    marching cubes input): ``(M, 8)`` indices and the sorted keys."""
    used = 0
    for i in range(cells.shape[0]):
        for c in range(8):
            key = _corner_key(cells, i, c, 1, nx, ny)
            if index_of[key] < 0:
                index_of[key] = 0
                used += 1
    keys = np.empty(used, dtype=np.int64)
    n = 0
    for key in range(index_of.shape[0]):
        if index_of[key] == 0:
            index_of[key] = n
            keys[n] = key
            n += 1
    cube = np.empty((cells.shape[0], 8), dtype=np.int64)
    for i in range(cells.shape[0]):
        for c in range(8):
            key = _corner_key(cells, i, c, 1, nx, ny)
            cube[i, c] = index_of[key]
    return cube, keys


class _NodeField:
    """A field of the winding number at fine-grid nodes, computed once per node (a dense array
    over the grid's nodes: a lookup, no sorting).

    ``winding``: ``(N, 3) -> (N,)`` winding numbers (called with grid-ordered points, coherent
    for the tree); ``transform``: winding numbers -> the field whose zero level set is wanted."""

    def __init__(self, winding, grid, transform):
        self.winding, self.grid, self.transform = winding, grid, transform
        size = int(np.prod(grid.shape))
        self.known = np.zeros(size, dtype=bool)
        self.wanted = np.zeros(size, dtype=bool)
        self.field = np.empty(size, dtype=np.float64)
        self.evaluations = 0

    def corner_field(self, cells, size):
        """The field at the corners of ``cells (M, 3)`` of ``size`` fine cells, ``(M, 8)``."""
        nx, ny, _ = self.grid.shape
        if _unknown_corners(cells, size, nx, ny, self.known, self.wanted):
            new = np.flatnonzero(self.wanted)  # sorted: grid order, coherent for the tree
            self.wanted[new] = False
            positions = _node_positions(new, nx, ny, self.grid.origin.astype(np.float64), float(self.grid.spacing))
            self.field[new] = self.transform(self.winding(positions))
            self.known[new] = True
            self.evaluations += len(new)
        return _corner_field(cells, size, nx, ny, self.field)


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
    winding = Winding(vertices, faces, exact)
    return refine_level_set(lambda p: winding(p, reorder=False), _occupancy_field, vertices, faces, grid,
                            block, dilate_above)


def refine_level_set(winding, transform, vertices, faces, grid, block, dilate_above=2):
    """Fine cells of ``grid`` that marching cubes turns into triangles for the zero level set of
    ``transform(W)``, found coarse to fine (:func:`sparse_crossing_cells`; the field may jump
    where W does, across the cloth ``vertices, faces``, and is smooth elsewhere).

    ``winding``: ``(N, 3) -> (N,)`` winding numbers of the mesh. A fine cell is returned when
    some corner value is ``<= 0`` and some ``> 0`` (libigl's classification), in refinement
    order. Returns ``(cells (M, 3), corner values (M, 8), evaluations)``.
    """
    cache = _NodeField(winding, grid, transform)
    corners = np.asarray(vertices, dtype=np.float64)[faces]  # (F, 3, 3)
    node_cells = np.array(grid.shape) - 1
    size = block
    n_cells = node_cells // size
    cells = _cells_from_keys(np.arange(int(np.prod(n_cells)), dtype=np.int64), n_cells[0], n_cells[1])
    while True:
        values = cache.corner_field(cells, size)  # (M, 8)
        if size == 1:
            straddle = _straddling(values)
            return cells[straddle], values[straddle], cache.evaluations
        touching = _touching_mask((corners - grid.origin) / (grid.spacing * size), *n_cells, TOUCH_SLACK)
        # A level set can dip into a cell between its corners (the flat dome of a cap over an
        # opening): keep cells whose corners come closer to 0 than the field varies across them.
        keep = _classify(values, cells, n_cells[0], n_cells[1], touching)
        if size > dilate_above:
            keep = _cells_from_keys(np.flatnonzero(_grown(cells, keep, *n_cells)), n_cells[0], n_cells[1])
        else:
            keep = cells[keep > 0]
        size //= 2
        n_cells = node_cells // size
        cells = _children(keep)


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


def marching_cubes(grid, cells, values):
    """Zero level set over the given fine cells.

    Returns
    -------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    edge_ends : (V, 2, 3) float64
        The grid edge each vertex lies on (its two end nodes).
    """
    nx, ny, _ = grid.shape
    cube_index, unique = _cube_indices(cells, nx, ny, np.full(int(np.prod(grid.shape)), -1, dtype=np.int32))
    node_values = np.empty(len(unique))
    node_values[cube_index.reshape(-1)] = values.reshape(-1)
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
    tri_index, ray_index, _ = segment_hits(RayMeshIntersector(cloth), start, direction, length)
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
    out_v, out_f, edge_ends = marching_cubes(grid, cells, values)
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
