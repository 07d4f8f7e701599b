import numpy as np
import pytest
import trimesh
import yaml

from lgnprep.errors import LgnprepError
from tests.reference import realdata_dir


def test_bound_garment_follows_the_pose(synthesized, making_body):
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.skinning import pose_garment, transfer_weights

    _, vertices, faces = synthesized["shirt", "long"]
    bones, weights = transfer_weights(vertices, faces, making_body)
    assert np.allclose(weights.sum(axis=1), 1.0)
    wrist = making_body.bone_labels.index("wrist.L")
    cuff = np.linalg.norm(vertices - making_body.bone_heads[wrist], axis=1) < 0.12
    assert cuff.sum() > 20
    for pose in ("rest", "arms_forward", "walk"):
        target = make_body(pose=pose)
        posed = pose_garment(vertices, bones, weights, making_body, target)
        assert np.isfinite(posed).all()
        before = np.linalg.norm(vertices[cuff] - making_body.bone_heads[wrist], axis=1)
        after = np.linalg.norm(posed[cuff] - target.bone_heads[wrist], axis=1)
        assert np.abs(after - before).max() < 0.02, pose  # the cuff moves with the wrist


def test_makehuman_suits_fit_anny_in_every_pose(tmp_path, anny_available):
    from lgnprep.body import pose_names
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.build import import_makehuman
    from lgnprep.garments.library import load_garment
    from lgnprep.garments.makehuman import obj_vertex_lines
    from lgnprep.garments.skinning import pose_garment

    source = realdata_dir() / "makehuman"
    folders = import_makehuman([source], tmp_path, log=lambda m: None)
    garments = [load_garment(f) for f in folders]
    for suit in sorted(source.glob("*.mhclo")):
        pieces = [g for g in garments if g.id.startswith(suit.stem + "_")]
        assert sum(len(g.vertices) for g in pieces) == len(obj_vertex_lines(suit.with_suffix(".obj")))
        assert {g.category for g in pieces} == {"shirt", "pant"}
    rest = make_body(pose="rest")
    for pose in pose_names():
        target = make_body(pose=pose)
        for garment in garments:
            posed = pose_garment(garment.vertices, garment.bones, garment.weights, rest, target)
            assert np.isfinite(posed).all() and posed.shape == garment.vertices.shape


def test_mapping_file_overrides_the_category(tmp_path, anny_available):
    from lgnprep.garments.build import import_makehuman

    mapping = tmp_path / "map.yaml"
    mapping.write_text(yaml.safe_dump({"female_casualsuit01": {0: {"category": "coat", "sleeve": "short"}}}))
    source = realdata_dir() / "makehuman" / "female_casualsuit01.mhclo"
    folders = import_makehuman([source], tmp_path / "lib", mapping=mapping, log=lambda m: None)
    meta = yaml.safe_load((folders[0] / "garment.yaml").read_text())
    assert meta["category"] == "coat" and meta["category_from"] == "mapping file"


def test_real_garment_imports_with_units(tmp_path, anny_available):
    from lgnprep.garments.build import import_garment
    from lgnprep.garments.library import load_garment

    path = realdata_dir() / "da_tshirt.obj"
    folder = import_garment(path, "shirt", tmp_path, sleeve="short", units="cm", floor=True, licence="MIT")
    garment = load_garment(folder)
    assert len(garment.vertices) == 2799 and garment.meta["source_units"] == "cm"
    with pytest.raises(LgnprepError, match=r"da_tshirt\.obj: .*--units"):
        import_garment(path, "shirt", tmp_path, sleeve="short")


def test_bad_garment_inputs(tmp_path, anny_available):
    from lgnprep.garments.build import import_garment
    from lgnprep.geometry.shapes import open_tube, sphere

    closed = tmp_path / "ball.ply"
    trimesh.Trimesh(*sphere(), process=False).export(closed)
    with pytest.raises(LgnprepError, match=r"ball\.ply: a closed mesh .*not a garment"):
        import_garment(closed, "shirt", tmp_path, sleeve="short")
    with pytest.raises(LgnprepError, match="unknown category 'hat'"):
        import_garment(closed, "hat", tmp_path)
    with pytest.raises(LgnprepError, match="needs --sleeve"):
        import_garment(closed, "coat", tmp_path)
    tube = tmp_path / "tube.ply"
    trimesh.Trimesh(*open_tube(), process=False).export(tube)
    with pytest.raises(LgnprepError, match=r"tube\.ply: 2 boundary loops, a shirt has 4"):
        import_garment(tube, "shirt", tmp_path, sleeve="long")


def test_library_errors_name_the_file(tmp_path, synthesized, making_body):
    from lgnprep.garments.library import load_garment, save_garment
    from lgnprep.garments.skinning import transfer_weights

    _, vertices, faces = synthesized["skirt", None]
    bones, weights = transfer_weights(vertices, faces, making_body)
    meta = {"id": "s", "category": "skirt", "source": "test", "licence": "CC0-1.0", "body": {}}
    folder = save_garment(tmp_path / "s", vertices, faces, meta, bones, weights, making_body.bone_labels)
    assert len(load_garment(folder).vertices) == len(vertices)
    (folder / "mesh.ply").write_bytes((folder / "mesh.ply").read_bytes()[:-12] + b"\0" * 12)
    with pytest.raises(LgnprepError, match=r"mesh\.ply: sha256 differs"):
        load_garment(folder)
    (folder / "garment.yaml").unlink()
    with pytest.raises(LgnprepError, match=r"garment\.yaml: missing"):
        load_garment(folder)
