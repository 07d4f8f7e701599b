import numpy as np

from lgnprep.geometry import GarmentField, signed_distance
from lgnprep.geometry.shapes import open_tube, sphere
from tests.reference import assert_close


def _chord_error(vertices, faces, radius):
    """How far the icosphere's faces sink below the true sphere (max sagitta)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return radius - np.abs(np.einsum("ij,ij->i", normal, a)).min()


def test_sphere_sdf_matches_analytic_within_chord_error():
    radius = 0.2
    vertices, faces = sphere(radius=radius, subdivisions=4)
    rng = np.random.default_rng(5)
    points = rng.uniform(-0.4, 0.4, size=(5000, 3))
    sdf = signed_distance(vertices, faces, points)
    analytic = np.linalg.norm(points, axis=1) - radius
    assert_close(sdf, analytic, _chord_error(vertices, faces, radius) + 1e-12, "sphere SDF")
    inside = np.linalg.norm(points, axis=1) < radius - 0.01
    assert np.all(sdf[inside] < 0) and np.all(sdf[~inside & (analytic > 0.01)] > 0)


def test_return_closest_points_lie_on_the_mesh():
    vertices, faces = sphere(radius=0.2, subdivisions=3)
    points = np.array([[0.5, 0.0, 0.0], [0.0, 0.05, 0.0]])
    sdf, closest = signed_distance(vertices, faces, points, return_closest=True)
    assert_close(np.linalg.norm(points - closest, axis=1), np.abs(sdf), 1e-12)


def test_garment_field_sdf_of_tube_is_cylinder_distance():
    radius, height = 0.1, 0.4
    field = GarmentField(*open_tube(radius, height, sections=96, rings=9), resolution=128)
    rng = np.random.default_rng(6)
    # Points beside the wall, away from the caps, where the closed surface is the cylinder.
    angle = rng.uniform(0, 2 * np.pi, 2000)
    r = rng.uniform(0.03, 0.2, 2000)
    y = rng.uniform(-0.1, 0.1, 2000)
    points = np.stack([r * np.cos(angle), y, r * np.sin(angle)], axis=1)
    # The remesh's vertices on the wall are snapped onto the cloth, so the error is the
    # polygon's chord error (5e-5 m) plus the facets' sagitta, not half a grid cell (1.8 mm).
    assert_close(field.sdf(points), r - radius, 1e-4, "tube SDF")
    # The surface is computed once and reused.
    first = field.watertight_mesh[0]
    field.sdf(points[:10])
    assert field.watertight_mesh[0] is first


def test_garment_field_answers_every_field():
    field = GarmentField(*open_tube(sections=32, rings=5), resolution=48)
    # Inside; far outside (W -> 0); beyond an opening on the axis (0 < W < 0.76).
    points = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 0.5, 0.0]])
    w = field.winding(points)
    assert_close(field.occupancy(points), w - 0.5, 1e-15)
    assert_close(field.open_region(points), w * (w - 0.75), 1e-15)
    assert field.gif(points).tolist() == [1, 0, 0]
    assert field.sdf(points)[0] < 0 < field.sdf(points)[1]


def test_queries_in_spatial_order_give_libigls_values():
    """signed_distance queries in Morton order: the same values and closest points, bit for bit,
    as libigl's call on the points as given."""
    import igl

    from lgnprep.geometry.sdf import signed_distance

    vertices, faces = sphere(radius=0.3, subdivisions=4)
    points = np.random.default_rng(6).uniform(-0.6, 0.6, (20000, 3))
    values, closest = signed_distance(vertices, faces, points, return_closest=True)
    direct, _, nearest, _ = igl.signed_distance(points, vertices, faces,
                                                igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
    assert np.array_equal(values, direct) and np.array_equal(closest, nearest)


def _probes(vertices, faces, rng):
    """Points near the surface, exactly at vertices, on edge midpoints and just off face centres:
    every kind of closest feature."""
    near = vertices[rng.integers(0, len(vertices), 3000)] + rng.normal(0, 0.01, (3000, 3))
    at_vertices = vertices[rng.integers(0, len(vertices), 300)]
    edges = vertices[faces[rng.integers(0, len(faces), 300)][:, :2]].mean(axis=1) + rng.normal(0, 1e-3, (300, 3))
    centres = vertices[faces[rng.integers(0, len(faces), 300)]].mean(axis=1) + rng.normal(0, 1e-4, (300, 3))
    far = rng.uniform(-0.5, 0.5, (1000, 3))
    return np.concatenate([near, at_vertices, edges, centres, far])


def test_distance_tree_equals_libigl_signed_distance():
    """The kept tree gives libigl's distances, faces and closest points bit for bit, and the
    signs of libigl's pseudonormal test, on a closed sphere and on an open tube (both sides of
    its wall, its rims), with queries in and out of Morton order (more and fewer than 4,096)."""
    import igl

    from lgnprep.geometry.sdf import DistanceTree

    rng = np.random.default_rng(11)
    for vertices, faces in (sphere(radius=0.2, subdivisions=4), open_tube(0.1, 0.4, sections=48, rings=7)):
        vertices, faces = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
        tree = DistanceTree(vertices, faces)
        for points in (_probes(vertices, faces, rng), _probes(vertices, faces, rng)[:500]):
            expected, face, closest, _ = igl.signed_distance(
                points, vertices, faces, igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
            distance, our_face, our_closest, normal = tree.query(points)
            assert np.array_equal(np.abs(distance), np.abs(np.asarray(expected).ravel()))
            assert np.array_equal(our_face, np.asarray(face).ravel())
            assert np.array_equal(our_closest, np.asarray(closest))
            assert np.array_equal(np.sign(distance), np.sign(np.asarray(expected).ravel()))
            assert np.allclose(np.linalg.norm(normal, axis=1), 1.0)
    analytic_points = rng.uniform(-0.4, 0.4, (3000, 3))
    vertices, faces = sphere(radius=0.2, subdivisions=4)
    distance = DistanceTree(vertices, faces).query(analytic_points)[0]
    analytic = np.linalg.norm(analytic_points, axis=1) - 0.2
    assert_close(distance, analytic, _chord_error(vertices, faces, 0.2) + 1e-12, "sphere SDF of the kept tree")


def test_a_zero_area_face_does_not_poison_the_signs():
    """A degenerate face (two equal corners) and an unreferenced vertex: the same values as the
    clean mesh, signs included (libigl's own vertex normals turn NaN next to such a face)."""
    vertices, faces = sphere(radius=0.2, subdivisions=3)
    vertices, faces = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
    dirty_v = np.vstack([vertices, [[5.0, 5.0, 5.0]]])
    dirty_f = np.vstack([faces, [[faces[0, 0], faces[0, 0], faces[0, 1]]]])
    rng = np.random.default_rng(0)
    points = np.concatenate([rng.uniform(-0.4, 0.4, (5000, 3)), vertices[faces[0]] * 1.05])
    clean = signed_distance(vertices, faces, points)
    for dirty_faces in (dirty_f, dirty_f.astype(np.int32)):
        assert np.array_equal(signed_distance(dirty_v, dirty_faces, points), clean)
