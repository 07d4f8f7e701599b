from pathlib import Path

from lgnprep.io import manifest

ROOT = Path(__file__).resolve().parents[2]


def test_the_repository_manifest_matches_the_shipped_files():
    checked, problems = manifest.verify(ROOT / "data_manifest.yaml")
    assert checked >= 5 and problems == []


def test_record_and_verify_catch_missing_and_changed_files(tmp_path):
    a, b = tmp_path / "a.bin", tmp_path / "sub" / "b.bin"
    b.parent.mkdir()
    a.write_bytes(b"one")
    b.write_bytes(b"two")
    path = tmp_path / "data_manifest.yaml"
    manifest.record(path, "stage", [a, b], inputs={"thing": {"path": str(a), "sha256": manifest.sha256_file(a)}})
    assert manifest.verify(path) == (3, [])
    b.write_bytes(b"owt")  # the recorded size: hashed
    a.unlink()
    checked, problems = manifest.verify(path)
    assert checked == 3
    assert sorted(problems) == sorted([f"stage: {a} is missing", f"stage: {b} changed (sha256 differs from the manifest)",
                                       f"input thing: {a} is missing"])
    b.write_bytes(b"changed")  # another size: told without hashing
    assert f"stage: {b} changed (7 bytes, the manifest records 3; not hashed)" in manifest.verify(path)[1]


def test_paths_recorded_from_another_working_directory_verify(tmp_path, monkeypatch):
    """Stages may be given relative paths: the manifest stores them relative to its own folder."""
    run = tmp_path / "outputs" / "demo"
    (run / "garments").mkdir(parents=True)
    mesh = run / "garments" / "mesh.ply"
    mesh.write_bytes(b"ply")
    monkeypatch.chdir(tmp_path)
    relative = Path("outputs/demo/garments/mesh.ply")
    manifest.record(Path("outputs/demo/data_manifest.yaml"), "garments", [relative],
                    inputs={"garments": [{"id": "g", "path": str(relative), "sha256": manifest.sha256_file(mesh)}]})
    data = manifest.load(run / "data_manifest.yaml")
    assert data["inputs"]["garments"][0]["path"] == "garments/mesh.ply"
    assert data["outputs"]["garments"][0]["path"] == "garments/mesh.ply"
    monkeypatch.chdir(run.parent)  # verify from elsewhere
    assert manifest.verify(run / "data_manifest.yaml") == (2, [])
