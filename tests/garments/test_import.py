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
    folder = import_garment(path, "shirt", tmp_path, sleeve="short", units="cm", floor=True, licence="MIT", fit=False)
    garment = load_garment(folder)
    assert len(garment.vertices) == 2799 and garment.meta["source_units"] == "cm"
    with pytest.raises(LgnprepError, match=r"da_tshirt\.obj: .*--units"):
        import_garment(path, "shirt", tmp_path, sleeve="short", fit=False)


def test_bad_garment_inputs(tmp_path, anny_available):
    from lgnprep.garments.build import import_garment
    from lgnprep.geometry.shapes import open_tube, sphere

    closed = tmp_path / "ball.ply"
    trimesh.Trimesh(*sphere(), process=False).export(closed)
    with pytest.raises(LgnprepError, match=r"ball\.ply: a closed mesh .*not a garment"):
        import_garment(closed, "shirt", tmp_path, sleeve="short", fit=False)
    with pytest.raises(LgnprepError, match="unknown category 'hat'"):
        import_garment(closed, "hat", tmp_path, fit=False)
    with pytest.raises(LgnprepError, match="needs --sleeve"):
        import_garment(closed, "coat", tmp_path, fit=False)
    tube = tmp_path / "tube.ply"
    trimesh.Trimesh(*open_tube(), process=False).export(tube)
    with pytest.raises(LgnprepError, match=r"tube\.ply: 2 boundary loops, a shirt has 4"):
        import_garment(tube, "shirt", tmp_path, sleeve="long", fit=False)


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


# -- real assets: orientation, repair, placement ------------------------------------------------

def _write(path, vertices, faces):
    trimesh.Trimesh(vertices, faces, process=False).export(path)
    return path


@pytest.fixture(scope="module")
def shirt(synthesized):
    """A synthesized short-sleeve shirt on the T-pose body: ``(vertices, faces)``."""
    _, vertices, faces = synthesized["shirt", "short"]
    return vertices, faces


def test_a_flipped_garment_imports_as_the_original_and_says_so(shirt, tmp_path):
    from lgnprep.garments.build import import_garment
    from lgnprep.garments.library import load_garment
    from lgnprep.geometry.winding import winding_number

    vertices, faces = shirt
    lines = []
    kwargs = dict(sleeve="short", body="anny:pose=t_pose", place="none", log=lines.append)
    original = load_garment(import_garment(_write(tmp_path / "shirt.ply", vertices, faces), "shirt",
                                           tmp_path / "a", **kwargs, fit=False))
    flipped = load_garment(import_garment(_write(tmp_path / "flipped.ply", vertices, faces[:, ::-1]), "shirt",
                                          tmp_path / "b", **kwargs, fit=False))
    assert any("flipped.ply: inside out" in line and "faces flipped" in line for line in lines)
    assert not any("shirt.ply: inside out" in line for line in lines)
    assert flipped.meta["orientation"].startswith("flipped") and original.meta["orientation"] == "as in the file"
    points = np.random.default_rng(0).uniform(vertices.min(0) - 0.1, vertices.max(0) + 0.1, (3000, 3))
    a = winding_number(original.vertices, original.faces, points, exact=True)
    b = winding_number(flipped.vertices, flipped.faces, points, exact=True)
    assert np.abs(a - b).max() < 1e-9 and (a > 0.5).any()


def test_an_inside_out_outfit_layer_is_refused_by_sample_fields(tmp_path):
    from lgnprep.fields.stage import sample_fields
    from lgnprep.geometry.shapes import open_tube, sphere
    from tests.reference import write_outfit

    v, f = open_tube(0.15, 0.5, 32, 10)
    write_outfit(tmp_path / "outfits", "o0000_rest", [("body", *sphere(0.1, 3)), ("shirt", v, f[:, ::-1])])
    reports = sample_fields(tmp_path / "outfits", tmp_path / "shards", config={
        "surface_count": 256, "gif_count": 256, "boundary_count": 32, "remesh_resolution": 32, "gif_resolution": 16},
        log=lambda m: None)
    (error,) = reports[0]["failed"].values()
    assert "layer_01_shirt.ply: layer 1 (shirt) is inside out" in error


def _damaged(vertices, faces, hole_radius, back=False):
    """The shirt with a tiny extra piece, a hole in the chest (or the back) and a non-manifold edge."""
    side = vertices[:, 2].min() if back else vertices[:, 2].max()
    chest = np.argmin(np.linalg.norm(vertices - [0.0, vertices[:, 1].mean(), side], axis=1))
    hole = (np.linalg.norm(vertices[faces].mean(axis=1) - vertices[chest], axis=1) < hole_radius)
    kept = faces[~hole]
    edge = kept[len(kept) // 2][:2]  # an interior edge gets a third face
    far = vertices.max(axis=0) + 0.3
    extra_v = np.array([far, far + [0.01, 0, 0], far + [0, 0.01, 0]])
    n = len(vertices)
    spike = np.array([[edge[0], edge[1], n + 3]])
    all_v = np.concatenate([vertices, extra_v, [vertices[edge].mean(axis=0) + [0.0, 0.0, 0.02]]])
    all_f = np.concatenate([kept, [[n, n + 1, n + 2]], spike])
    return all_v, all_f


def test_a_damaged_garment_is_repaired_to_its_openings(shirt, tmp_path):
    from lgnprep.garments.build import import_garment
    from lgnprep.garments.library import load_garment
    from lgnprep.geometry import mesh_topology

    vertices, faces = shirt
    damaged_v, damaged_f = _damaged(vertices, faces, 0.02)
    before = mesh_topology(damaged_f, len(damaged_v))
    assert before.boundary_loops > 4 and before.components == 2 and before.non_manifold_edges == 1
    garment = load_garment(import_garment(_write(tmp_path / "damaged.ply", damaged_v, damaged_f), "shirt",
                                          tmp_path / "lib", sleeve="short", body="anny:pose=t_pose", place="none", fit=False))
    after = mesh_topology(garment.faces, len(garment.vertices))
    assert after.boundary_loops == 4 and after.components == 1 and after.is_edge_manifold
    report = garment.meta["repair"]
    assert report["small_pieces_dropped"] == 1 and report["non_manifold_edges"] == 1
    assert report["holes_filled"] >= 1 and report["boundary_loops"] == 4


def test_a_garment_that_cannot_be_repaired_is_refused_with_the_counts(shirt, tmp_path):
    from lgnprep.garments.build import import_garment

    vertices, faces = shirt
    torn_v, torn_f = _damaged(vertices, faces, 0.1, back=True)  # a tear 20 cm across: too wide for a hole
    with pytest.raises(LgnprepError, match=r"torn\.ply: 5 openings \(.*no part of the body \(2\d\.\d cm across\).*\), "
                                           r"a shirt with short sleeves has 4"):
        import_garment(_write(tmp_path / "torn.ply", torn_v, torn_f), "shirt", tmp_path / "lib", sleeve="short",
                       body="anny:pose=t_pose", place="none", fit=False)


def _messy(vertices, faces, seed=0):
    """What a scan looks like: the garment with its vertices shaken (1.5 mm), its openings
    jagged (rim shaken 3 mm, 30% of the rim faces dropped, not where two openings are within 4 cm
    of each other), 30 jagged holes of 0.8-3 cm radius at least 6 cm from the rim and each other,
    20 stray pieces 1-4 cm off the cloth, a duplicate face and a non-manifold edge.
    Returns ``(vertices, faces, holes cut)``."""
    import scipy.spatial

    from lgnprep.garments.repair import boundary_loops

    rng = np.random.default_rng(seed)
    vertices = vertices + rng.normal(0, 0.0015, vertices.shape)
    loop = np.full(len(vertices), -1)
    for k, (half_edges, _) in enumerate(boundary_loops(vertices, faces)):
        loop[half_edges[:, 0]] = k
    rim = np.flatnonzero(loop >= 0)
    vertices[rim] += rng.normal(0, 0.003, (len(rim), 3))
    tree = scipy.spatial.cKDTree(vertices[rim])
    alone = np.array([(loop[rim[tree.query_ball_point(vertices[i], 0.04)]] == loop[i]).all() for i in rim])
    jagged = np.zeros(len(vertices), bool)
    jagged[rim[alone]] = True
    faces = faces[~((jagged[faces].sum(axis=1) >= 2) & (rng.random(len(faces)) < 0.3))]
    centres = vertices[faces].mean(axis=1)
    far = scipy.spatial.cKDTree(vertices[rim]).query(centres)[0] > 0.06
    seeds = []
    for k in rng.permutation(np.flatnonzero(far)):
        if all(np.linalg.norm(centres[k] - centres[j]) > 0.06 for j in seeds):
            seeds.append(k)
        if len(seeds) == 30:
            break
    drop = np.zeros(len(faces), bool)
    for k in seeds:
        radius = rng.uniform(0.008, 0.022) * (1 + 0.35 * rng.random(len(faces)))
        drop |= np.linalg.norm(centres - centres[k], axis=1) < radius
    faces = faces[~drop]
    normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    extra_v, extra_f = [], []
    for k in rng.choice(len(faces), 20, replace=False):
        base = vertices[faces[k]].mean(axis=0) + normals[k] * rng.uniform(0.01, 0.04)
        n = len(vertices) + len(extra_v)
        extra_v += [base, base + [0.008, 0, 0], base + [0, 0.008, 0], base + [0.008, 0.008, 0.002]]
        extra_f += [[n, n + 1, n + 2], [n + 1, n + 3, n + 2]]
    middle = len(faces) // 2
    extra_v.append(vertices[faces[middle][:2]].mean(axis=0) + normals[middle] * 0.01)
    extra_f.append([faces[middle][0], faces[middle][1], len(vertices) + len(extra_v) - 1])
    return np.concatenate([vertices, extra_v]), np.concatenate([faces, extra_f, faces[:1]]), len(seeds)


def test_a_messy_scan_of_a_dress_repairs_into_its_four_openings(synthesized, tmp_path):
    """Openings are told from holes by the body passing through them, not by their perimeter:
    the jagged armholes (about 1 m round) are kept, 30 holes up to 7 cm across are filled."""
    from lgnprep.garments.build import import_garment
    from lgnprep.garments.library import load_garment
    from lgnprep.geometry import mesh_topology, signed_distance

    _, clean_v, clean_f = synthesized["dress", "none"]
    vertices, faces, cut = _messy(clean_v, clean_f)
    before = mesh_topology(faces, len(vertices))
    assert cut == 30 and before.components == 21 and before.boundary_loops > 50 and before.non_manifold_edges
    garment = load_garment(import_garment(_write(tmp_path / "scan.ply", vertices, faces), "dress", tmp_path / "lib",
                                          sleeve="none", body="anny:pose=t_pose", place="none", fit=False))
    after = mesh_topology(garment.faces, len(garment.vertices))
    clean = mesh_topology(clean_f, len(clean_v))
    assert after.boundary_loops == 4 and after.components == 1 and after.is_edge_manifold
    assert after.genus == clean.genus == 0
    report = garment.meta["repair"]
    assert sorted(o["part"] for o in report["openings"]) == ["left arm", "legs", "neck", "right arm"]
    assert report["small_pieces_dropped"] >= 20 and report["duplicate_faces"] == 1 and report["non_manifold_edges"] == 1
    assert report["holes_filled"] >= 30 and all(hole["span_cm"] < 8 for hole in report["holes"]), report["holes"]
    assert sum(piece["distance_cm"] >= 0.4 for piece in report["pieces_dropped"]) >= 20  # the strays, off the cloth
    # the filled cloth lies where the clean cloth was
    gap = np.abs(signed_distance(clean_v, clean_f, garment.vertices))
    assert np.median(gap) < 0.003 and gap.max() < 0.02, (np.median(gap), gap.max())


def test_a_sleeved_garment_whose_arms_share_its_top_is_refused(tmp_path, anny_available):
    """A strapless top imported as short-sleeved: its two openings are named, and the error says
    what to pass."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.build import import_garment
    from lgnprep.garments.synth import Landmarks
    from lgnprep.geometry.shapes import open_tube

    body = make_body(pose="rest")
    marks = Landmarks.from_body(body)
    v, f = open_tube(0.2, 0.35, 48, 12)  # round the chest and hips, open at both ends
    v = v + [0.0, float(marks.shoulder[:, 1].mean()) - 0.12 - v[:, 1].max(), float(marks.neck[2])]
    f = np.delete(f, [100, 400, 700], axis=0)  # three small holes: 5 boundary loops
    path = _write(tmp_path / "tube.ply", v, f)
    with pytest.raises(LgnprepError, match=r"tube\.ply: 2 openings \(.*\), a dress with short sleeves has 4; each arm "
                                           r"needs its own opening: pass --sleeve none"):
        import_garment(path, "dress", tmp_path / "lib", sleeve="short", place="none", fit=False)


def test_a_garment_moved_off_the_body_is_placed_back(shirt, tmp_path):
    """Translated, turned 20 degrees about +Y and scaled by 10%: placed back within 1 cm (median)."""
    from lgnprep.garments.build import import_garment
    from lgnprep.garments.library import load_garment

    vertices, faces = shirt
    angle = np.radians(20.0)
    turn = np.array([[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]])
    centre = vertices.mean(axis=0)
    moved = 1.1 * (vertices - centre) @ turn.T + centre + [0.12, -0.06, 0.09]
    garment = load_garment(import_garment(_write(tmp_path / "moved.ply", moved, faces), "shirt", tmp_path / "lib",
                                          sleeve="short", body="anny:pose=t_pose", fit=False))
    assert len(garment.vertices) == len(vertices)
    error = np.linalg.norm(garment.vertices - vertices, axis=1)
    assert np.median(error) < 0.01, np.median(error)
    fit = garment.meta["placement"]
    assert fit["scale"] == pytest.approx(1 / 1.1, abs=0.02) and abs(fit["rotation_deg"] + 20) < 2
    assert set(fit["openings_m"]) == {"neck", "left sleeve", "right sleeve"}
