"""The demo pipeline at its smallest setting, the manifest, and the export to the LGN layout."""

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
             "holdout_combinations": 0},  # one combination: train on it, infer on its front view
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


def test_export_of_the_anny_outfit_reads_as_the_official_loader_reads(demo, tmp_path):
    """The official contract (tests/export/contract.py) on a real anny outfit; the export needs
    no torch (run in a process where importing torch fails)."""
    import subprocess
    import sys

    from tests.export.contract import pgn_mask, silhouette_share, walk

    out, _ = demo
    config = tmp_path / "small.yaml"
    config.write_text(yaml.safe_dump({"sample_fields": SMALLEST["sample_fields"], "render_views": {"views": 2}}))
    code = ("import sys; sys.modules['torch'] = None\n"
            "from lgnprep.cli import main\n"
            f"sys.exit(main(['export', {str(out / 'outfits')!r}, '--out', {str(tmp_path / 'lgn')!r}, "
            f"'--config', {str(config)!r}]))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "resolved config:" in result.stdout
    items = walk(tmp_path / "lgn")
    summary = yaml.safe_load((tmp_path / "lgn" / "export_summary.json").read_text())
    assert len(items) == 2 * sum(row["outfits"] for row in summary["combos"].values())
    assert len(items) + 2 * len(summary["unmapped"]) == 2  # one outfit, two views
    for item in items:
        assert min(silhouette_share(item).values()) >= 0.99, item["stem"]
        garments = [g for g in item["labels"] if g != "body"]
        coat = item["stem"].split("_")[3]
        assert pgn_mask(item["pgn"], "coat" if coat else garments[-1]).any()
