import igl
import numpy as np
import pytest
import trimesh

from lgnprep.errors import MeshError
from lgnprep.geometry import mesh_topology, watertight
from lgnprep.geometry.shapes import demo_tshirt, open_tube, sphere
from lgnprep.geometry.watertight import CUBE_CORNERS, is_manifold


def _assert_closed_manifold(vertices, faces):
    topology = mesh_topology(faces, len(vertices))
    assert topology.is_closed and topology.is_edge_manifold, topology
    ok, status = is_manifold(vertices, faces)
    assert ok, status


def _vertex_set(vertices):
    return set(map(tuple, np.round(vertices, 12)))


def test_cube_corner_order_is_libigls():
    n = 10
    axis = np.linspace(-1, 1, n)
    z, y, x = np.meshgrid(axis, axis, axis, indexing="ij")
    positions = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)  # x fastest
    values = np.linalg.norm(positions - [0.1, 0.05, 0.02], axis=1) - 0.6
    dense_v, dense_f, _ = igl.marching_cubes(values, positions, n, n, n, 0.0)
    i, j, k = (a.ravel() for a in np.meshgrid(*[np.arange(n - 1)] * 3, indexing="ij"))
    cubes = np.stack([(i + a) + n * ((j + b) + n * (k + c)) for a, b, c in CUBE_CORNERS], axis=1)
    sparse_v, sparse_f, _ = igl.marching_cubes(values, positions, cubes, 0.0)
    assert len(sparse_f) == len(dense_f)
    centroid = lambda v, f: set(map(tuple, np.round(v[f].mean(axis=1), 10)))  # noqa: E731
    assert centroid(sparse_v, sparse_f) == centroid(dense_v, dense_f)


def test_open_tube_closes_with_its_volume():
    radius, height = 0.1, 0.4
    vertices, faces = open_tube(radius=radius, height=height, sections=96, rings=9)
    closed_v, closed_f = watertight(vertices, faces, resolution=128)
    _assert_closed_manifold(closed_v, closed_f)
    topology = mesh_topology(closed_f)
    assert topology.components == 1 and topology.genus == 0
    volume = trimesh.Trimesh(closed_v, closed_f, process=False).volume
    assert volume == pytest.approx(np.pi * radius**2 * height, rel=0.03)


def test_result_is_outward_oriented():
    vertices, faces = open_tube(sections=48, rings=5)
    closed_v, closed_f = watertight(vertices, faces, resolution=64)
    normals = np.cross(
        closed_v[closed_f[:, 1]] - closed_v[closed_f[:, 0]],
        closed_v[closed_f[:, 2]] - closed_v[closed_f[:, 0]],
    )
    centres = closed_v[closed_f].mean(axis=1)
    side = np.abs(centres[:, 1]) < 0.15  # the tube wall, away from the caps
    radial = centres[side] * np.array([1.0, 0.0, 1.0])
    assert np.all(np.einsum("ij,ij->i", normals[side], radial) > 0)


@pytest.mark.parametrize(
    "mesh", [open_tube(sections=48, rings=5), demo_tshirt(spacing=0.02)], ids=["tube", "tshirt"]
)
def test_sparse_refinement_equals_dense_grid(mesh):
    vertices, faces = mesh
    sparse_v, sparse_f, sparse_info = watertight(vertices, faces, resolution=72, return_info=True)
    dense_v, dense_f, dense_info = watertight(
        vertices, faces, resolution=72, dense=True, return_info=True
    )
    assert sparse_info.cells == dense_info.cells
    assert len(sparse_f) == len(dense_f)
    assert _vertex_set(sparse_v) == _vertex_set(dense_v)
    assert sparse_info.evaluations < dense_info.evaluations / 3


def test_closed_input_gives_its_own_surface():
    vertices, faces = sphere(radius=0.2, subdivisions=3)
    closed_v, _ = watertight(vertices, faces, resolution=64)
    radii = np.linalg.norm(closed_v, axis=1)
    spacing = 0.4 * 1.16 / 63
    assert np.all(np.abs(radii - 0.2) < spacing)


def test_rejects_a_mesh_that_encloses_nothing():
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    with pytest.raises(MeshError, match="zero extent|no zero level set"):
        watertight(square[:, [0, 2, 1]] * [1, 0, 1], np.array([[0, 1, 2], [0, 2, 3]]), 32)


def test_rejects_bad_parameters():
    vertices, faces = open_tube(sections=8, rings=2)
    with pytest.raises(ValueError, match="power of two"):
        watertight(vertices, faces, block=6)
    with pytest.raises(ValueError, match="resolution must be at least"):
        watertight(vertices, faces, resolution=10)


def test_touching_mask_of_a_flat_triangle_is_the_cells_it_covers():
    from lgnprep.geometry.watertight import TOUCH_SLACK, _touching_mask

    # the triangle x, y >= 0.2, x + y <= 3.7 in the plane z = 2.5 meets cell (i, j, 2) iff i + j <= 3
    n = (6, 6, 5)
    triangle = np.array([[[0.2, 0.2, 2.5], [3.5, 0.2, 2.5], [0.2, 3.5, 2.5]]])
    mask = _touching_mask(triangle, *n, TOUCH_SLACK).reshape(n[::-1])  # (z, y, x)
    i, j = np.meshgrid(np.arange(6), np.arange(6), indexing="xy")
    expected = np.zeros(n[::-1], dtype=bool)
    expected[2] = i + j <= 3
    assert np.array_equal(mask, expected)


def test_touching_mask_never_misses_a_cell_a_triangle_passes_through():
    from lgnprep.geometry.watertight import TOUCH_SLACK, _touching_mask

    rng = np.random.default_rng(4)
    n = np.array([9, 7, 8])
    corners = rng.uniform(0, 1, (200, 1, 3)) * n + rng.normal(0, 1.5, (200, 3, 3))
    mask = _touching_mask(corners, *n, TOUCH_SLACK)
    # points on the triangles (barycentric samples) lie in cells that must be marked
    u, v = rng.random((2, 200, 400))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    points = corners[:, :1] + u[..., None] * (corners[:, 1:2] - corners[:, :1]) + v[..., None] * (corners[:, 2:] - corners[:, :1])
    cell = np.floor(points.reshape(-1, 3)).astype(int)
    inside = ((cell >= 0) & (cell < n)).all(axis=1)
    cell = cell[inside]
    assert mask[cell[:, 0] + n[0] * (cell[:, 1] + n[1] * cell[:, 2])].all()
    # and only cells within the triangles' bounding boxes
    boxes = np.zeros(n[::-1], dtype=bool)
    for tri in corners:
        lo = np.clip(np.floor(tri.min(axis=0) - TOUCH_SLACK).astype(int), 0, n - 1)
        hi = np.clip(np.floor(tri.max(axis=0) + TOUCH_SLACK).astype(int), 0, n - 1)
        boxes[lo[2]:hi[2] + 1, lo[1]:hi[1] + 1, lo[0]:hi[0] + 1] = True
    assert not (mask & ~boxes.reshape(-1)).any()
    assert mask.sum() < boxes.sum()  # tighter than the boxes


def test_cube_indices_number_corner_nodes_in_sorted_order():
    from lgnprep.geometry.watertight import Grid, _cube_indices

    grid = Grid(origin=np.zeros(3), spacing=1.0, shape=(6, 5, 4))
    rng = np.random.default_rng(1)
    cells = rng.integers(0, [5, 4, 3], (40, 3))
    keys = grid.node_key(cells[:, None, :] + CUBE_CORNERS[None])
    cube, unique = _cube_indices(cells, 6, 5, np.full(6 * 5 * 4, -1, dtype=np.int32))
    expected_unique, inverse = np.unique(keys, return_inverse=True)
    assert np.array_equal(unique, expected_unique)
    assert np.array_equal(cube, inverse.reshape(keys.shape))


@pytest.mark.parametrize("name", ["da_tshirt.obj", "da_polo.obj", "da_dress_shortsleeve.obj"])
def test_sparse_refinement_equals_dense_grid_on_real_garments(name):
    from lgnprep.io import load_mesh
    from tests.reference import realdata_dir

    mesh = load_mesh(realdata_dir() / name, units="cm")
    sparse_v, _, sparse_info = watertight(mesh.vertices, mesh.faces, resolution=96, return_info=True)
    dense_v, _, dense_info = watertight(mesh.vertices, mesh.faces, resolution=96, dense=True, return_info=True)
    assert sparse_info.cells == dense_info.cells
    assert _vertex_set(sparse_v) == _vertex_set(dense_v)
