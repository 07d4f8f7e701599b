import numpy as np

from lgnprep.geometry import mesh_topology
from lgnprep.geometry.shapes import open_tube, sphere
from lgnprep.geometry.topology import boundary_edges


def test_open_tube_counts():
    _, faces = open_tube(sections=16, rings=4)
    t = mesh_topology(faces)
    assert (t.vertices, t.faces, t.boundary_loops, t.components, t.genus) == (64, 96, 2, 1, 0)
    assert len(boundary_edges(faces)) == 32 and t.is_edge_manifold and not t.is_closed


def test_sphere_is_closed_genus_zero():
    _, faces = sphere(subdivisions=2)
    t = mesh_topology(faces)
    assert t.is_closed and t.euler_characteristic == 2 and t.genus == 0


def test_torus_has_genus_one():
    import trimesh

    torus = trimesh.creation.torus(major_radius=0.3, minor_radius=0.1)
    t = mesh_topology(np.asarray(torus.faces))
    assert t.is_closed and t.genus == 1


def test_fin_and_flipped_face_are_reported():
    fin = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])  # three faces on edge (0, 1)
    assert mesh_topology(fin).non_manifold_edges == 1
    flipped = np.array([[0, 1, 2], [0, 1, 3]])  # both traverse 0 -> 1
    assert mesh_topology(flipped).inconsistent_edges == 1
