import numpy as np
import pytest

from lgnprep.errors import MeshError
from lgnprep.io import load_mesh
from lgnprep.io.mesh import clean_mesh

QUAD_STRIP_OBJ = """\
# two quads, the middle edge's vertices written twice (a UV seam) and one stray vertex
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 1 0 0
v 1 1 0
v 2 0 0
v 2 1 0
v 9 9 9
vt 0 0
f 1 2 3 4
f 5 7 8 6
"""


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_quads_triangulated_seams_merged_strays_dropped(tmp_path):
    mesh = load_mesh(_write(tmp_path, "strip.obj", QUAD_STRIP_OBJ))
    assert mesh.faces.shape == (4, 3)
    assert mesh.vertices.shape == (6, 3)
    assert mesh.merged_vertices == 2 and mesh.unreferenced_vertices == 1
    assert mesh.topology.boundary_loops == 1 and mesh.topology.inconsistent_edges == 0
    assert mesh.vertices.dtype == np.float64 and mesh.faces.dtype == np.int64
    assert "2 vertices merged at UV seams" in mesh.summary()


def test_units_are_converted(tmp_path):
    centimetres = "v 0 0 0\nv 200 0 0\nv 0 150 0\nv 0 0 30\nf 1 2 3\nf 1 3 4\n"
    path = _write(tmp_path, "cm.obj", centimetres)
    with pytest.raises(MeshError, match=r"cm\.obj: .*too large.*--units cm\|mm"):
        load_mesh(path)
    mesh = load_mesh(path, units="cm")
    assert np.ptp(mesh.vertices, axis=0).tolist() == pytest.approx([2.0, 1.5, 0.3])
    metres = _write(tmp_path, "metres.obj", centimetres.replace("200", "2").replace("150", "1.5").replace(" 30", " 0.3"))
    with pytest.raises(MeshError, match=r"metres\.obj: .*likely wrong"):
        load_mesh(metres, units="mm")
    with pytest.raises(MeshError, match="unknown units 'inch'"):
        load_mesh(path, units="inch")


@pytest.mark.parametrize(
    "name, text, message",
    [
        ("nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
        ("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "NaN or inf"),
        ("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", "NaN or inf"),
        ("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n", "does not exist"),
        ("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "zero area"),
        ("range.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
         "property float y\nproperty float z\nelement face 1\nproperty list uchar int "
         "vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "missing vertices"),
        ("mesh.xyz", "0 0 0\n", "unsupported format"),
        ("garbage.ply", "this is not a ply file\n", "cannot be read"),
    ],
)
def test_bad_files_get_clear_errors_naming_the_file(tmp_path, name, text, message):
    path = _write(tmp_path, name, text)
    with pytest.raises(MeshError, match=message) as caught:
        load_mesh(path)
    assert str(path) in str(caught.value)


def test_missing_file(tmp_path):
    with pytest.raises(MeshError, match=r"absent\.obj: no such file"):
        load_mesh(tmp_path / "absent.obj")


def test_clean_mesh_reports_dropped_degenerate_faces():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], dtype=float)
    faces = np.array([[0, 1, 2], [0, 1, 3]])  # the second is collinear
    v, f, counts = clean_mesh(vertices, faces, "test")
    assert counts["degenerate_faces"] == 1 and counts["unreferenced_vertices"] == 1
    assert f.tolist() == [[0, 1, 2]] and len(v) == 3


def test_other_formats_load(tmp_path):
    import trimesh

    from lgnprep.geometry.shapes import open_tube

    vertices, faces = open_tube(sections=12, rings=3)
    for suffix in ("ply", "off", "glb"):
        path = tmp_path / f"tube.{suffix}"
        trimesh.Trimesh(vertices, faces, process=False).export(path)
        mesh = load_mesh(path)
        assert mesh.topology.boundary_loops == 2 and len(mesh.faces) == len(faces)
