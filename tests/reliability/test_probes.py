"""Files from strangers (issue 28, docs/reliability.md): every hostile-but-fair probe in one table.

Each probe builds its tiny input under ``tmp_path/in`` beside a sentinel folder ``tmp_path/victim``,
runs one command, and must end with the expected exit status and one line naming the cause,
or be handled correctly; nothing outside the command's ``--out`` (``tmp_path/out``) may be
written or deleted. No anny: every refusal comes before the body model is needed.
"""

import json
import os
import shutil
import subprocess

import h5py
import numpy as np
import pytest

from lgnprep.cli import main
from lgnprep.geometry.shapes import open_tube
from lgnprep.io.mesh import write_ply
from tests.reference import sleeve_outfit_layers, write_outfit

TINY_FIELDS = {"surface_count": 256, "gif_count": 256, "boundary_count": 32, "remesh_resolution": 24,
               "gif_resolution": 16}


# ----- inputs -------------------------------------------------------------------------------
def _mhclo(folder, name="shirt", obj_file=None, rows=None, scale="x_scale 10 20 1.0", obj_lines=3):
    folder.mkdir(parents=True, exist_ok=True)
    rows = rows if rows is not None else ["0 1 2 0.3 0.3 0.4 0 0 0"] * 3
    text = ["basemesh hm08", f"name {name}", f"obj_file {obj_file or 'shirt.obj'}", scale,
            "y_scale 30 40 1.0", "z_scale 50 60 1.0", "verts 0", *rows]
    (folder / "shirt.mhclo").write_text("\n".join(text) + "\n")
    (folder / "shirt.obj").write_text("".join(f"v {k} 0 0\n" for k in range(obj_lines)) + "f 1 2 3\n")
    return folder


def _outfit(root, **changes):
    folder = write_outfit(root / "outfits", "o0000_rest", sleeve_outfit_layers())
    meta = json.loads((folder / "outfit.json").read_text())
    for key, value in changes.items():
        if key == "mesh1":
            meta["layers"][1]["mesh"] = value
        else:
            meta[key] = value
    (folder / "outfit.json").write_text(json.dumps(meta))
    return folder


def _fields_config(root):
    path = root / "fields.yaml"
    path.write_text(json.dumps({"sample_fields": TINY_FIELDS}))
    return path


def _sample(root):
    return ["sample-fields", str(root / "outfits"), "--out", str(root.parent / "out"), "--config",
            str(_fields_config(root))]


def _library(root, **changes):
    folder = root / "lib" / "g0"
    folder.mkdir(parents=True)
    vertices, faces = open_tube(0.15, 0.4, 12, 4)
    if changes.pop("bad_face", False):
        faces = faces.copy()
        faces[0, 0] = len(vertices) + 7
    write_ply(folder / "mesh.ply", vertices, faces)
    from lgnprep.io.checksum import sha256_file

    meta = {"id": "g0", "category": "skirt", "units": "m", "source": "test", "licence": "CC0-1.0", "body": {},
            "mesh": "mesh.ply", "sha256": sha256_file(folder / "mesh.ply"), **changes}
    import yaml

    (folder / "garment.yaml").write_text(yaml.safe_dump(meta))
    bones = np.zeros((len(vertices), 1), np.int64)
    np.savez(folder / "skinning.npz", bones=bones, weights=np.ones((len(vertices), 1)), bone_labels=np.array(["root"]))
    return root / "lib"


def _bomb(levels=9):
    lines = ['a0: &a0 ["x","x","x","x","x","x","x","x","x"]']
    lines += [f"a{k}: &a{k} [*a{k - 1},*a{k - 1},*a{k - 1},*a{k - 1},*a{k - 1},*a{k - 1},*a{k - 1},*a{k - 1},"
              f"*a{k - 1}]" for k in range(1, levels)]
    return "\n".join(lines) + f"\nseed: *a{levels - 1}\n"


def _manifest(root, path_text):
    root.mkdir(parents=True, exist_ok=True)
    (root / "data_manifest.yaml").write_text(json.dumps(
        {"schema_version": 1, "inputs": {}, "outputs": {"x": [{"path": path_text, "sha256": "0" * 64, "bytes": 1}]}}))
    return ["manifest", "verify", str(root / "data_manifest.yaml")]


# ----- probes: (build(tmp_path/in) -> argv, exit statuses allowed, words the message holds) --
def p_mhclo_name_parent(root):
    return ["garments", "import-makehuman", str(_mhclo(root / "mh", name="../../victim")), "--out",
            str(root.parent / "out")]


def p_mhclo_name_absolute(root):
    return ["garments", "import-makehuman", str(_mhclo(root / "mh", name=str(root.parent / "victim"))),
            "--out", str(root.parent / "out")]


def p_mhclo_obj_file_path(root):
    return ["garments", "import-makehuman", str(_mhclo(root / "mh", obj_file="../../victim/secret.obj")),
            "--out", str(root.parent / "out")]


def p_mhclo_negative_index(root):
    return ["garments", "import-makehuman", str(_mhclo(root / "mh", rows=["-5 1 2 0.3 0.3 0.4 0 0 0"] * 3)),
            "--out", str(root.parent / "out")]


def p_mhclo_non_numeric(root):
    return ["garments", "import-makehuman", str(_mhclo(root / "mh", rows=["0 1 2 0.3 abc 0.4 0 0 0"] * 3)),
            "--out", str(root.parent / "out")]


def p_mhclo_scale_vertex_out_of_range(root):
    return ["garments", "import-makehuman", str(_mhclo(root / "mh", scale="x_scale 10 99999 1.0")),
            "--out", str(root.parent / "out")]


def p_mhclo_row_count(root):
    return ["garments", "import-makehuman", str(_mhclo(root / "mh", obj_lines=5)), "--out", str(root.parent / "out")]


def p_outfit_mesh_absolute(root):
    elsewhere = root.parent / "victim" / "elsewhere.ply"
    write_ply(elsewhere, *open_tube(0.1, 0.2, 8, 2))
    _outfit(root, mesh1=str(elsewhere))
    return _sample(root)


def p_outfit_mesh_parent(root):
    _outfit(root, mesh1="../../../victim/elsewhere.ply")
    return _sample(root)


def p_outfit_mesh_symlink(root):
    folder = _outfit(root)
    elsewhere = root.parent / "victim" / "elsewhere.ply"
    write_ply(elsewhere, *open_tube(0.1, 0.2, 8, 2))
    target = folder / json.loads((folder / "outfit.json").read_text())["layers"][1]["mesh"]
    target.unlink()
    target.symlink_to(elsewhere)
    return _sample(root)


def p_outfit_covers_string(root):
    _outfit(root, covers=["1>0"])
    return _sample(root)


def p_outfit_covers_out_of_range(root):
    _outfit(root, covers=[[5, 0]])
    return _sample(root)


def p_outfit_id_slash(root):
    _outfit(root, id="../o0000_rest")
    return _sample(root)


def p_outfit_id_mismatch(root):
    _outfit(root, id="o0001_rest")
    return _sample(root)


def p_outfit_layers_dict(root):
    _outfit(root, layers={"0": "body"})
    return _sample(root)


def p_yaml_bomb(root):
    root.mkdir(parents=True)
    (root / "bomb.yaml").write_text(_bomb())
    return ["sample-fields", str(root), "--out", str(root.parent / "out"), "--config", str(root / "bomb.yaml")]


def p_yaml_too_large(root):
    root.mkdir(parents=True)
    (root / "big.yaml").write_text("seed: 0\n" + "#" * (5 * 2**20))
    return ["sample-fields", str(root), "--out", str(root.parent / "out"), "--config", str(root / "big.yaml")]


def p_manifest_outside(root):
    return _manifest(root, "../../victim/secret.txt")


def p_manifest_device(root):
    return _manifest(root, "/dev/zero")


def p_manifest_fifo(root):
    argv = _manifest(root, "pipe")
    os.mkfifo(root / "pipe")
    return argv


def p_manifest_outputs_list(root):
    root.mkdir(parents=True)
    (root / "data_manifest.yaml").write_text(json.dumps({"inputs": {}, "outputs": ["a", "b"]}))
    return ["manifest", "verify", str(root / "data_manifest.yaml")]


def p_config_sigma_zero(root):
    root.mkdir(parents=True)
    (root / "c.yaml").write_text("sample_fields: {sigma: 0}\n")
    return ["sample-fields", str(root), "--out", str(root.parent / "out"), "--config", str(root / "c.yaml")]


def p_config_surface_count_huge(root):
    root.mkdir(parents=True)
    (root / "c.yaml").write_text("sample_fields: {surface_count: 1000000000000}\n")
    return ["sample-fields", str(root), "--out", str(root.parent / "out"), "--config", str(root / "c.yaml")]


def p_flag_workers_negative(root):
    _outfit(root)
    return _sample(root) + ["--workers", "-3"]


def p_flag_size_huge(root):
    _outfit(root)
    return ["render-views", str(root / "outfits"), "--out", str(root.parent / "out"), "--size", "100000"]


def p_library_face_out_of_range(root):
    return ["garments", "show", str(_library(root, bad_face=True)), "--out", str(root.parent / "out" / "l.png")]


def p_library_mesh_absolute(root):
    elsewhere = root.parent / "victim" / "elsewhere.ply"
    write_ply(elsewhere, *open_tube(0.1, 0.2, 8, 2))
    return ["garments", "show", str(_library(root, mesh=str(elsewhere))), "--out", str(root.parent / "out" / "l.png")]


def p_library_id_path(root):
    return ["garments", "show", str(_library(root, id="../x")), "--out", str(root.parent / "out" / "l.png")]


def p_fields_duplicate_faces(root):
    root.mkdir(parents=True)
    vertices, faces = open_tube(0.15, 0.4, 16, 6)
    write_ply(root / "dup.ply", vertices, np.concatenate([faces, faces[:10]]))
    return ["fields", str(root / "dup.ply"), "--out", str(root.parent / "out"), "--resolution", "24"]


PROBES = [
    (p_mhclo_name_parent, (2,), "not a plain name"),
    (p_mhclo_name_absolute, (2,), "not a plain name"),
    (p_mhclo_obj_file_path, (2,), "obj_file"),
    (p_mhclo_negative_index, (2,), "indexes base vertex"),
    (p_mhclo_non_numeric, (2,), "not a row of numbers"),
    (p_mhclo_scale_vertex_out_of_range, (2,), "x_scale"),
    (p_mhclo_row_count, (2,), "on line"),
    (p_outfit_mesh_absolute, (1,), "leaves its folder"),
    (p_outfit_mesh_parent, (1,), "leaves its folder"),
    (p_outfit_mesh_symlink, (1,), "symlink out of its folder"),
    (p_outfit_covers_string, (1,), "'covers'[0]"),
    (p_outfit_covers_out_of_range, (1,), "'covers'[0]"),
    (p_outfit_id_slash, (1,), "not a plain name"),
    (p_outfit_id_mismatch, (1,), "must agree"),
    (p_outfit_layers_dict, (1,), "non-empty list"),
    (p_yaml_bomb, (2,), "alias"),
    (p_yaml_too_large, (2,), "refused"),
    (p_manifest_outside, (1,), "outside the manifest's folder"),
    (p_manifest_device, (1,), "outside the manifest's folder"),
    (p_manifest_fifo, (1,), "not a regular file"),
    (p_manifest_outputs_list, (2,), "key 'outputs'"),
    (p_config_sigma_zero, (2,), "allowed range"),
    (p_config_surface_count_huge, (2,), "allowed range"),
    (p_flag_workers_negative, (2,), "allowed range"),
    (p_flag_size_huge, (2,), "allowed range"),
    (p_library_face_out_of_range, (2,), "missing vertices"),
    (p_library_mesh_absolute, (2,), "leaves its folder"),
    (p_library_id_path, (2,), "not a plain name"),
    (p_fields_duplicate_faces, (2,), "duplicate faces"),
]


def _tree(folder):
    """``{relative path: bytes}`` of every file under ``folder`` (symlinks as their target text)."""
    found = {}
    for path in sorted(folder.rglob("*")):
        if path.is_symlink():
            found[str(path.relative_to(folder))] = os.readlink(path).encode()
        elif path.is_file():
            found[str(path.relative_to(folder))] = path.read_bytes()
    return found


@pytest.mark.parametrize("probe, statuses, words", PROBES, ids=[p[0].__name__[2:] for p in PROBES])
def test_probe(probe, statuses, words, tmp_path, capsys):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "secret.txt").write_text("do not touch")
    (victim / "secret.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    argv = probe(tmp_path / "in")
    before = _tree(victim)
    status = main(argv)
    captured = capsys.readouterr()
    output = captured.out + captured.err
    assert status in statuses, output[-2000:]
    assert words in output, output[-2000:]
    assert "Traceback" not in output
    assert _tree(victim) == before, "something outside --out was written or deleted"
    for entry in tmp_path.iterdir():
        assert entry.name in ("victim", "in", "out"), f"{entry} written outside --out"


def test_yaml_error_quotes_a_short_prefix_of_a_huge_value(tmp_path, capsys):
    """A typed key given a huge (alias-free) value: the message stays short."""
    (tmp_path / "c.yaml").write_text("seed: [" + ",".join(["1"] * 200_000) + "]\n")
    assert main(["sample-fields", str(tmp_path), "--out", str(tmp_path / "out"), "--config",
                 str(tmp_path / "c.yaml")]) == 2
    assert len(capsys.readouterr().err) < 600


# ----- shards: damage and foreign provenance are never taken as complete ---------------------
@pytest.fixture()
def shard_folder(tmp_path):
    root = tmp_path / "in"
    _outfit(root)
    assert main(_sample(root)) == 0
    return root, tmp_path / "out", tmp_path / "out" / "fields-00000-of-00001.h5"


def _set_attribute(path, where, key, value):
    with h5py.File(path, "r+") as handle:
        handle[where].attrs[key] = value


@pytest.mark.parametrize("where, key, value, words", [
    ("/outfits/o0000_rest", "layer_categories", json.dumps(["body", "skirt", "coat"]), "digest"),
    ("/outfits/o0000_rest", "covers", json.dumps([[2, 1], [2, 0], [1, 1]]), "digest"),
    ("/", "lgnprep_version", "9.9.9", "unknown to this lgnprep"),
    ("/", "schema_version", 1, "schema 1"),
])
def test_a_changed_or_foreign_shard_is_refused_and_redone(shard_folder, where, key, value, words, capsys):
    root, out, path = shard_folder
    with h5py.File(path, "r") as handle:
        original = handle["outfits/o0000_rest/sdf/points"][()]
    _set_attribute(path, where, key, value)
    capsys.readouterr()
    assert main(["inspect", str(path), "--png", str(out / "x.png")]) == 2
    assert words in capsys.readouterr().err
    assert main(_sample(root)) == 0
    assert "1 to write" in capsys.readouterr().out  # not kept as complete
    assert main(["inspect", str(path), "--png", str(out / "x.png")]) == 0
    with h5py.File(path, "r") as handle:
        assert np.array_equal(handle["outfits/o0000_rest/sdf/points"][()], original)


def test_hidden_temp_folders_are_no_outfits_and_stale_ones_are_removed(tmp_path, capsys):
    root = tmp_path / "in"
    _outfit(root)
    stale = root / "outfits" / ".o0000_rest.tmp-999999999"
    shutil.copytree(root / "outfits" / "o0000_rest", stale)
    old = stale.stat().st_mtime - 3600
    os.utime(stale, (old, old))
    stale_shard = tmp_path / "out" / ".fields-00000-of-00001.h5.tmp-999999999.h5"
    stale_shard.parent.mkdir()
    stale_shard.write_bytes(b"half")
    os.utime(stale_shard, (old, old))
    assert main(_sample(root)) == 0
    assert "temporary leftover" in capsys.readouterr().out
    assert not stale_shard.exists()
    with h5py.File(tmp_path / "out" / "fields-00000-of-00001.h5", "r") as handle:
        assert list(handle["outfits"]) == ["o0000_rest"]


def test_a_full_disk_is_one_line_and_leaves_no_temp_file(tmp_path, capsys):
    mount = tmp_path / "full"
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount)],
                                           capture_output=True).returncode != 0:
        pytest.skip("a small tmpfs cannot be mounted here (needs root and mount rights)")
    try:
        root = tmp_path / "in"
        _outfit(root)
        config = root / "big.yaml"
        config.write_text(json.dumps({"sample_fields": dict(TINY_FIELDS, surface_count=40000)}))
        status = main(["sample-fields", str(root / "outfits"), "--out", str(mount / "out"), "--config", str(config)])
        err = capsys.readouterr().err
        assert status == 1
        assert "no space left on device writing" in err and "Traceback" not in err
        assert [p.name for p in (mount / "out").iterdir()] == ["fields_config.json"]
    finally:
        subprocess.run(["umount", str(mount)], check=False)


def test_a_checkpoint_without_config_or_truncated_names_the_cause(tmp_path):
    torch = pytest.importorskip("torch")
    from lgnprep.errors import LgnprepError
    from lgnprep.net.train import load_checkpoint

    torch.save({"model": {}}, tmp_path / "a.pt")
    with pytest.raises(LgnprepError, match="missing config"):
        load_checkpoint(tmp_path / "a.pt")
    torch.save({"model": {"w": torch.zeros(1000)}, "config": {"model": {}}}, tmp_path / "b.pt")
    data = (tmp_path / "b.pt").read_bytes()
    (tmp_path / "b.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(LgnprepError, match="truncated"):
        load_checkpoint(tmp_path / "b.pt")


def test_export_skips_and_counts_a_bad_outfit(tmp_path, capsys):
    root = tmp_path / "in"
    _outfit(root, covers=[[9, 9]])
    assert main(["export", str(root / "outfits"), "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "export_summary.json").read_text())
    assert list(summary["invalid"]) == ["o0000_rest"]
    assert "invalid outfit folder" in capsys.readouterr().out
