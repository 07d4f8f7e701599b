"""Every real mesh in ../shared/realdata loads with its units and closes into a 2-manifold."""

import numpy as np
import pytest

from lgnprep.geometry import mesh_topology, watertight
from lgnprep.geometry.watertight import is_manifold
from lgnprep.io import load_mesh
from tests.reference import realdata_dir

# file, units, boundary loops, non-manifold edges (MANIFEST.tsv's counts)
REAL_MESHES = [
    ("da_tshirt.obj", "cm", 4, 0),
    ("da_polo.obj", "cm", 4, 11),
    ("da_dress_shortsleeve.obj", "dm", 4, 0),
    ("mh_female_generic.obj", "dm", 0, 0),
    ("gc_mean_all.obj", "m", 0, 0),
    ("makehuman/female_casualsuit01.obj", "dm", None, None),
    ("makehuman/female_sportsuit01.obj", "dm", None, None),
    ("makehuman/male_casualsuit02.obj", "dm", None, None),
]


@pytest.mark.parametrize("name, units, loops, non_manifold", REAL_MESHES, ids=[m[0] for m in REAL_MESHES])
def test_real_mesh_loads_and_closes(name, units, loops, non_manifold):
    path = realdata_dir() / name
    mesh = load_mesh(path, units=units)
    extent = np.ptp(mesh.vertices, axis=0)
    assert 0.3 < extent.max() < 2.2, f"{name}: {extent} m"
    if loops is not None:
        assert mesh.topology.boundary_loops == loops
        assert mesh.topology.non_manifold_edges == non_manifold
    closed_v, closed_f = watertight(mesh.vertices, mesh.faces, resolution=64)
    topology = mesh_topology(closed_f, len(closed_v))
    assert topology.is_closed and topology.is_edge_manifold
    assert is_manifold(closed_v, closed_f)[0]


def test_real_mesh_without_units_is_refused():
    from lgnprep.errors import MeshError

    with pytest.raises(MeshError, match=r"da_tshirt\.obj: .*--units"):
        load_mesh(realdata_dir() / "da_tshirt.obj")
