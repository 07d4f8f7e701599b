import numpy as np
import pytest

from lgnprep.body import pose_names
from lgnprep.errors import LgnprepError
from lgnprep.geometry import mesh_topology, winding_number
from lgnprep.geometry.watertight import is_manifold


def test_body_is_one_watertight_piece_in_our_frame(rest_body):
    body = rest_body
    t = mesh_topology(body.faces, len(body.vertices))
    assert t.is_closed and t.is_edge_manifold and t.components == 1 and t.genus == 0
    assert is_manifold(body.vertices, body.faces)[0]
    assert len(body.faces) == 26692 and body.full_vertices.shape == (19158, 3)
    extent = np.ptp(body.vertices, axis=0)
    assert extent[1] == pytest.approx(1.6, abs=0.25) and extent[1] > extent[0] > extent[2]
    # +Y up: the head is above the feet; +Z front: the toes reach far in front of the ankle.
    ankle = body.bone_heads[body.bone_labels.index("foot.L")]
    assert body.bone_heads[body.bone_labels.index("head")][1] > ankle[1] + 1.2
    foot = np.linalg.norm(body.vertices - ankle, axis=1) < 0.25
    foot &= body.vertices[:, 1] < ankle[1]
    assert body.vertices[foot, 2].max() - ankle[2] > 2 * (ankle[2] - body.vertices[foot, 2].min())
    volume = np.einsum("ij,ij->i", body.vertices[body.faces[:, 0]],
                       np.cross(body.vertices[body.faces[:, 1]], body.vertices[body.faces[:, 2]])).sum() / 6
    assert 0.03 < volume < 0.12  # m^3, outward oriented


def _overlap_count(body, points):
    return int(np.count_nonzero(winding_number(body.vertices, body.faces, points) > 1.5))


def test_seven_poses_without_nan_or_new_self_intersection(anny_available):
    from lgnprep.body.anny_body import linear_blend, make_body

    names = pose_names()
    assert len(names) == 7 and names[0] == "rest"
    rng = np.random.default_rng(0)
    rest = make_body(pose="rest")
    counts = {}
    for name in names:
        body = make_body(pose=name)
        assert np.isfinite(body.vertices).all() and body.vertices.shape == rest.vertices.shape
        # The exposed transforms reproduce anny's own skinning.
        again = linear_blend(body.full_rest_vertices, body.vertex_bones, body.vertex_weights,
                             body.bone_transforms)
        assert np.abs(again - body.full_vertices).max() < 1e-9
        lo, hi = body.vertices.min(axis=0), body.vertices.max(axis=0)
        points = rng.uniform(lo, hi, size=(120_000, 3))
        counts[name] = _overlap_count(body, points) / np.prod(hi - lo)  # per m^3 of bounds
    assert max(counts.values()) <= counts["rest"] + 2000, counts  # no new self-overlap volume


def test_poses_move_the_joints_they_should(anny_available):
    from lgnprep.body.anny_body import make_body

    rest, t_pose, walk = make_body(pose="rest"), make_body(pose="t_pose"), make_body(pose="walk")
    wrist = rest.bone_labels.index("wrist.L")
    shoulder = rest.bone_labels.index("upperarm01.L")
    arm = t_pose.bone_heads[wrist] - t_pose.bone_heads[shoulder]
    assert abs(np.degrees(np.arctan2(arm[1], arm[0]))) < 5  # horizontal in the T-pose
    assert rest.bone_heads[wrist][1] < rest.bone_heads[shoulder][1] - 0.2  # down in the A-pose
    foot = rest.bone_labels.index("foot.L")
    assert walk.bone_heads[foot][2] > rest.bone_heads[foot][2] + 0.1  # left foot forward (+Z)


def test_phenotype_sampling_and_errors(anny_available):
    from lgnprep.body.anny_body import check_phenotype, make_body, sample_phenotype

    a = sample_phenotype(np.random.default_rng(7))
    assert a == sample_phenotype(np.random.default_rng(7)) and set(a) == set(check_phenotype({}))
    tall = make_body({"height": 0.9})
    short = make_body({"height": 0.1})
    assert np.ptp(tall.vertices[:, 1]) > np.ptp(short.vertices[:, 1]) + 0.1
    with pytest.raises(LgnprepError, match="unknown body parameters"):
        check_phenotype({"shoe_size": 0.5})
    with pytest.raises(LgnprepError, match="outside"):
        check_phenotype({"age": 1.5})
    with pytest.raises(LgnprepError, match="unknown pose 'moonwalk'"):
        make_body(pose="moonwalk")


def test_the_model_cache_is_built_once_before_the_workers_start(tmp_path, monkeypatch):
    """An empty cache is built here, with a line saying how long it took; a cache that is
    there is not built again (the workers of a stage would each build it at once)."""
    from lgnprep.body import anny_body

    built, lines = [], []
    monkeypatch.setenv("LGNPREP_CACHE_DIR", str(tmp_path))

    def build():
        built.append(1)
        (tmp_path / "anny").mkdir(exist_ok=True)
        (tmp_path / "anny" / "model.pt").write_bytes(b"x")

    monkeypatch.setattr(anny_body, "anny_model", build)
    anny_body.ensure_model_cache(lines.append)
    assert built == [1] and len(lines) == 1 and "built and cached in" in lines[0] and str(tmp_path) in lines[0]
    anny_body.ensure_model_cache(lines.append)
    assert built == [1] and len(lines) == 1


def test_the_first_build_runs_on_one_thread_and_gives_the_threads_back(tmp_path, monkeypatch, anny_available):
    """On two torch threads the cache's body differed by 2e-14 m from one built on one, so the
    first build runs on one thread (wherever it runs); a cache that is there loads as it is."""
    import anny
    import torch

    from lgnprep.body import anny_body

    monkeypatch.setenv("LGNPREP_CACHE_DIR", str(tmp_path))
    seen = []
    monkeypatch.setattr(anny, "Anny", lambda **kw: seen.append(torch.get_num_threads()) or "model")
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        anny_body.anny_model.cache_clear()
        assert anny_body.anny_model() == "model"
        assert torch.get_num_threads() == 2
        (tmp_path / "anny" / "built").write_bytes(b"x")
        anny_body.anny_model.cache_clear()
        anny_body.anny_model()
        assert seen == [1, 2]
    finally:
        torch.set_num_threads(before)
        anny_body.anny_model.cache_clear()
