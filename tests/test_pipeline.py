"""The demo pipeline at its smallest setting, the manifest, and the export to the LGN layout."""

import pickle

import numpy as np
import pytest
import yaml

pytest.importorskip("pyrender", reason="the pipeline renders views")

SMALLEST = {
    "garments": {"count": 1, "spacing": 0.02},
    "combine": {"poses": ["t_pose"], "count": 1},
    "sample_fields": {"surface_count": 512, "gif_count": 512, "boundary_count": 64, "remesh_resolution": 48,
                      "gif_resolution": 24},
    "render_views": {"views": 2, "size": 32},
    "data": {"sdf_points": 256, "gif_points": 128, "surface_points": 128, "batch_size": 1, "workers": 0,
             "holdout_views": [0]},
    "train": {"checkpoint_every": 10, "phases": [{"name": "masks", "steps": 5}, {"name": "fields", "steps": 10},
                                                 {"name": "cov", "steps": 5}]},
    "infer": {"resolution": 24},
}


@pytest.fixture(scope="module")
def demo(tmp_path_factory, anny_available):
    from lgnprep.pipeline import run_pipeline

    config = yaml.safe_load(open("pipelines/demo.yaml"))
    for key, value in SMALLEST.items():
        config[key] = {**config.get(key, {}), **value}
    config["workers"] = 1
    root = tmp_path_factory.mktemp("demo")
    path = root / "smallest.yaml"
    path.write_text(yaml.safe_dump(config))
    report = run_pipeline(path, root / "out", log=lambda m: None)
    return root / "out", report


def test_report_lists_every_stage_with_outputs(demo):
    out, report = demo
    names = [entry["name"] for entry in report]
    assert names == ["garments", "combine", "sample-fields", "render-views", "train", "infer", "eval"]
    page = (out / "report.html").read_text()
    for entry in report:
        assert f"<h2>{entry['name']}</h2>" in page
        assert entry["files"] and all(p.exists() and p.stat().st_size > 0 for p in entry["files"])
        for picture in entry["pictures"]:
            assert picture.exists() and f'src="{picture.relative_to(out)}"' in page
    assert "Chamfer cm" in report[-1]["summary"]
    assert (out / "garments" / "garments_stage_config.yaml").exists()
    assert (out / "shards" / "fields_config.json").exists()


def test_manifest_verifies_then_catches_a_changed_shard(demo):
    from lgnprep.cli import main
    from lgnprep.io.manifest import load, verify

    out, _ = demo
    data = load(out / "data_manifest.yaml")
    assert data["inputs"]["body"]["model"] == "anny" and "anny_version" in data["inputs"]["body"]
    assert {g["licence"] for g in data["inputs"]["garments"]} and all(len(g["sha256"]) == 64
                                                                      for g in data["inputs"]["garments"])
    assert {"garments", "combine", "sample-fields", "render-views", "train"} <= set(data["outputs"])
    checked, problems = verify(out / "data_manifest.yaml")
    assert checked > 20 and problems == []
    shard = sorted((out / "shards").glob("fields-*.h5"))[0]
    original = shard.read_bytes()
    try:
        shard.write_bytes(original + b"x")
        checked, problems = verify(out / "data_manifest.yaml")
        assert problems == [f"sample-fields: {shard} changed (sha256 differs from the manifest)"]
        assert main(["manifest", "verify", str(out / "data_manifest.yaml")]) == 1
    finally:
        shard.write_bytes(original)


def test_export_has_the_official_keys_shapes_and_colours(demo, tmp_path):
    from PIL import Image

    from lgnprep.export import export_lgn

    out, _ = demo
    assert export_lgn(out / "outfits", out / "shards", tmp_path, log=lambda m: None) == 1
    renders = sorted((tmp_path / "RENDERS").rglob("*.pgn.png"))
    assert len(renders) == 2  # two views
    front = [p for p in renders if "_v" not in p.name][0]
    stem = front.name[: -len(".pgn.png")]
    parts = stem.split("_")
    assert parts[0] == "t-pose" and len(parts) == 6  # pose and the 5 garment slots
    bgr = np.asarray(Image.open(front).convert("RGB"))[..., ::-1]  # as cv2.imread reads it
    official = {(0, 0, 0), (0, 65, 145), (65, 0, 65), (65, 145, 0), (65, 0, 145), (145, 65, 65),
                (150, 180, 220), (190, 220, 255)}
    assert {tuple(c) for c in bgr.reshape(-1, 3)} <= official
    assert len({tuple(c) for c in bgr.reshape(-1, 3)}) >= 3
    pickles = sorted((tmp_path / "GEO").rglob("*.pkl"))
    assert {p.stem for p in pickles} >= {"body"}
    for path in pickles:
        data = pickle.load(open(path, "rb"))
        assert data["surface_pts"].shape == data["nmls"].shape and data["surface_pts"].shape[1] == 3
        assert data["P"].shape == (len(data["sdf"]), 3)
        if path.stem != "body":
            assert set(data) == {"surface_pts", "nmls", "P", "sdf", "ind_surface_pts", "ind_nmls", "ind_P",
                                 "ind_sdf", "ind_edges"}
            assert data["ind_P"].shape == (len(data["ind_sdf"]), 3) and data["ind_edges"].shape[1:] == (2, 3)
            assert 0 < (data["ind_sdf"] < 0).mean() < 1
            assert (front.parent / f"{stem}_{path.stem}_ind.png").exists()
