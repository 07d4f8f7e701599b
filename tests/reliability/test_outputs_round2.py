"""Files from strangers, round 2 (issue 38): what combine copies into an outfit, the folders a
stage replaces, names and links, and the ``--out`` folder itself.

Each probe builds its tiny input under ``tmp_path/in`` beside a sentinel folder
``tmp_path/victim``, runs one command, and must end with the expected exit status and exactly
one line naming the file and the cause, no traceback, and nothing outside ``--out``
(``tmp_path/out``) written or deleted. No anny body: every refusal comes before the body is
built (combine's checks run when the library is read, before any posing).
"""

import errno
import json
import os
import subprocess

import numpy as np
import pytest
import yaml

from lgnprep.appearance.fabric import sample_fabric
from lgnprep.appearance.uv import box_uv
from lgnprep.cli import main
from lgnprep.errors import LgnprepError
from lgnprep.geometry.shapes import open_tube
from lgnprep.io.checksum import sha256_file
from lgnprep.io.mesh import write_ply
from lgnprep.outfits.folder import write_outfit
from lgnprep.run.lock import out_lock
from tests.reliability.test_probes import _outfit, _sample, _tree


# ----- inputs -------------------------------------------------------------------------------
def _garment(lib, garment_id="g0", folder_name=None, uv=None, appearance="sampled", **changes):
    """A one-garment library (a sleeveless dress: a combination of its own): mesh, garment.yaml
    with a sampled fabric, skinning and texture coordinates; ``changes`` override garment.yaml."""
    folder = lib / (folder_name or garment_id)
    folder.mkdir(parents=True)
    vertices, faces = open_tube(0.15, 0.4, 12, 4)
    write_ply(folder / "mesh.ply", vertices, faces)
    meta = {"id": garment_id, "category": "dress", "sleeve": "none", "units": "m", "source": "test",
            "licence": "CC0-1.0", "body": {}, "mesh": "mesh.ply", "sha256": sha256_file(folder / "mesh.ply")}
    if appearance == "sampled":
        meta["appearance"] = {"fabric": sample_fabric(np.random.default_rng(3))}
    elif appearance is not None:
        meta["appearance"] = appearance
    meta.update(changes)
    (folder / "garment.yaml").write_text(yaml.safe_dump(meta))
    np.savez(folder / "skinning.npz", bones=np.zeros((len(vertices), 1), np.int64),
             weights=np.ones((len(vertices), 1)), bone_labels=np.array(["root"]))
    np.save(folder / "uv.npy", box_uv(vertices, faces) if uv is None else uv(len(faces)))
    return lib


def _fabric(**changes):
    return {"fabric": dict(sample_fabric(np.random.default_rng(3)), **changes)}


def _combine(root, **garment):
    return ["combine", str(_garment(root / "lib", **garment)), "--out", str(root.parent / "out"), "--poses", "1",
            "--count", "1", "--no-preview"]


def _garment_mesh(root, name="g0"):
    root.mkdir(parents=True, exist_ok=True)
    write_ply(root / f"{name}.ply", *open_tube(0.15, 0.4, 12, 4))
    return root / f"{name}.ply"


def _import(root, name="g0"):
    return ["garments", "import", str(_garment_mesh(root, name)), "--category", "skirt", "--out",
            str(root.parent / "out")]


# ----- probes: (build(tmp_path/in) -> argv, exit status, words the one error line holds) ------
def p_combine_fabric_seed_negative(root):
    return _combine(root, appearance=_fabric(seed=-1))


def p_combine_fabric_roughness_nan(root):
    return _combine(root, appearance=_fabric(roughness=float("nan")))


def p_combine_fabric_colours_text(root):
    return _combine(root, appearance=_fabric(colours="red"))


def p_combine_fabric_kind_unknown(root):
    return _combine(root, appearance=_fabric(kind="lace"))


def p_combine_fabric_extra_key(root):
    return _combine(root, appearance=_fabric(notes="x" * 1000))


def p_combine_appearance_list(root):
    return _combine(root, appearance=["fabric"])


def p_combine_uv_nan(root):
    return _combine(root, uv=lambda faces: np.full((faces, 3, 2), np.nan, np.float32))


def p_combine_uv_text(root):
    return _combine(root, uv=lambda faces: np.full((faces, 3, 2), "a"))


def p_combine_source_2mb(root):
    return _combine(root, source="s" * 2_000_000)


def p_name_newline_mesh_file(root):
    return _import(root, "g0\n")


def p_name_newline_garment_id(root):
    lib = _garment(root / "lib", garment_id="g0\n")
    return ["garments", "show", str(lib), "--out", str(root.parent / "out" / "l.png")]


def p_garment_folder_symlink(root):
    _garment(root.parent / "victim" / "lib")
    (root / "lib").mkdir(parents=True)
    (root / "lib" / "g0").symlink_to(root.parent / "victim" / "lib" / "g0")
    return ["combine", str(root / "lib"), "--out", str(root.parent / "out"), "--poses", "1", "--count", "1"]


def p_garment_yaml_symlink(root):
    _garment(root.parent / "victim" / "lib")
    lib = _garment(root / "lib")
    (lib / "g0" / "garment.yaml").unlink()
    (lib / "g0" / "garment.yaml").symlink_to(root.parent / "victim" / "lib" / "g0" / "garment.yaml")
    return ["garments", "show", str(lib), "--out", str(root.parent / "out" / "l.png")]


def p_outfit_folder_symlink(root):
    real = _outfit(root.parent / "victim")
    (root / "outfits").mkdir(parents=True)
    (root / "outfits" / real.name).symlink_to(real)
    return _sample(root)


def p_outfit_json_symlink(root):
    real = _outfit(root.parent / "victim")
    folder = _outfit(root)
    (folder / "outfit.json").unlink()
    (folder / "outfit.json").symlink_to(real / "outfit.json")
    return _sample(root)


def p_outfit_json_fifo(root):
    folder = _outfit(root)
    (folder / "outfit.json").unlink()
    os.mkfifo(folder / "outfit.json")
    return _sample(root)


PROBES = [
    (p_combine_fabric_seed_negative, 2, "'appearance.fabric'.seed -1: outside the allowed range"),
    (p_combine_fabric_roughness_nan, 2, "'appearance.fabric'.roughness nan: outside the allowed range"),
    (p_combine_fabric_colours_text, 2, "'appearance.fabric'.colours 'red'"),
    (p_combine_fabric_kind_unknown, 2, "'appearance.fabric'.kind 'lace'"),
    (p_combine_fabric_extra_key, 2, "'appearance.fabric': expected a mapping of"),
    (p_combine_appearance_list, 2, "key 'appearance': expected a mapping"),
    (p_combine_uv_nan, 2, "NaN or infinite texture coordinates"),
    (p_combine_uv_text, 2, "holds text values"),
    (p_combine_source_2mb, 2, "key 'source': expected a text of at most 2,000 characters"),
    (p_name_newline_mesh_file, 2, "not a plain name"),
    (p_name_newline_garment_id, 2, "not a plain name"),
    (p_garment_folder_symlink, 2, "the garment folder is a symlink out of"),
    (p_garment_yaml_symlink, 2, "garment.yaml 'garment.yaml' is a symlink out of its folder"),
    (p_outfit_folder_symlink, 1, "the outfit folder is a symlink out of"),
    (p_outfit_json_symlink, 1, "outfit.json 'outfit.json' is a symlink out of its folder"),
    (p_outfit_json_fifo, 1, "not a regular file (an outfit.json must be one)"),
]


def _run(argv):
    if argv[0] == "lgn":
        from lgnprep.cli.lgn import main as lgn_main

        return lgn_main(argv[1:])
    return main(argv)


def _one_line(output, words):
    """The one line of ``output`` that holds ``words`` (and no traceback anywhere)."""
    assert "Traceback" not in output, output[-3000:]
    lines = [line for line in output.splitlines() if words in line]
    assert len(lines) == 1, output[-3000:]
    assert len(lines[0]) < 1000, lines[0][:300]
    return lines[0]


@pytest.fixture()
def victim(tmp_path):
    folder = tmp_path / "victim"
    folder.mkdir()
    (folder / "secret.txt").write_text("do not touch")
    return folder


def _untouched(tmp_path, victim, before):
    assert _tree(victim) == before, "something outside --out was written or deleted"
    for entry in tmp_path.iterdir():
        assert entry.name in ("victim", "in", "out"), f"{entry} written outside --out"


@pytest.mark.parametrize("probe, status, words", PROBES, ids=[p[0].__name__[2:] for p in PROBES])
def test_probe(probe, status, words, tmp_path, victim, capsys):
    argv = probe(tmp_path / "in")
    before = _tree(victim)
    result = _run(argv)
    captured = capsys.readouterr()
    assert result == status, (captured.out + captured.err)[-3000:]
    _one_line(captured.out + captured.err, words)
    _untouched(tmp_path, victim, before)


# ----- folders: only what lgnprep wrote is replaced ------------------------------------------
def _foreign(folder, record=None):
    """A folder of the target's name holding someone's data (and, optionally, a record file)."""
    folder.mkdir(parents=True)
    (folder / "thesis.tex").write_text("years of work")
    if record:
        (folder / record[0]).write_text(record[1])
    return folder


FOREIGN = [
    ("import", lambda root: _import(root), "g0", None),
    ("import_other_id", lambda root: _import(root), "g0", ("garment.yaml", "id: g1\n")),
    ("synth", lambda root: ["garments", "synth", "--count", "1", "--no-drape", "--out", str(root.parent / "out")],
     "shirt_none_00", None),
    ("combine", lambda root: _combine(root), "o0000_rest", None),
    ("combine_other_id", lambda root: _combine(root), "o0000_rest", ("outfit.json", json.dumps({"id": "o9"}))),
    ("combine_record_is_a_link", lambda root: _combine(root), "o0000_rest", "link"),
]


@pytest.mark.parametrize("name, build, target, record", FOREIGN, ids=[c[0] for c in FOREIGN])
def test_a_folder_lgnprep_did_not_write_is_never_replaced(name, build, target, record, tmp_path, victim, capsys):
    argv = build(tmp_path / "in")
    if record == "link":  # a record that is a symlink to a real one elsewhere is not the folder's own
        (victim / "outfit.json").write_text(json.dumps({"id": target}))
        folder = _foreign(tmp_path / "out" / target)
        (folder / "outfit.json").symlink_to(victim / "outfit.json")
    else:
        folder = _foreign(tmp_path / "out" / target, record)
    before, mine = _tree(victim), _tree(folder)
    assert main(argv) == 2
    captured = capsys.readouterr()
    _one_line(captured.out + captured.err, f"{folder}: exists and is not a folder lgnprep wrote")
    assert _tree(folder) == mine
    _untouched(tmp_path, victim, before)


def test_a_file_of_the_target_name_is_refused_not_deleted(tmp_path, victim, capsys):
    argv = _import(tmp_path / "in")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "g0").write_text("a file, not a garment")
    assert main(argv) == 2
    _one_line(capsys.readouterr().err, f"{tmp_path / 'out' / 'g0'}: exists and is not a folder")
    assert (tmp_path / "out" / "g0").read_text() == "a file, not a garment"


def test_lgnprep_s_own_folders_and_links_stay_replaceable(tmp_path):
    from lgnprep.io.atomic import check_replaceable

    garment = _garment(tmp_path / "lib") / "g0"
    check_replaceable(garment, "garment.yaml")
    outfit = _outfit(tmp_path)
    check_replaceable(outfit, "outfit.json")
    (tmp_path / "link").symlink_to(garment)  # a link is replaced as a link: its target is untouched
    check_replaceable(tmp_path / "link", "garment.yaml")
    check_replaceable(tmp_path / "absent", "garment.yaml")


# ----- names ---------------------------------------------------------------------------------
def test_a_temp_name_with_a_trailing_newline_is_not_a_leftover(tmp_path, capsys):
    root = tmp_path / "in"
    _outfit(root)
    keep = tmp_path / "out" / ".fields.tmp-999999999\n"  # not lgnprep's: its pattern matches whole names
    keep.parent.mkdir()
    keep.write_text("mine")
    old = keep.stat().st_mtime - 3600
    os.utime(keep, (old, old))
    assert main(_sample(root)) == 0
    assert "temporary leftover" not in capsys.readouterr().out
    assert keep.read_text() == "mine"


# ----- one run per output folder -------------------------------------------------------------
LOCKED = [
    ("combine", lambda root: _combine(root)),
    ("garments_synth", lambda root: ["garments", "synth", "--count", "1", "--no-drape", "--out",
                                     str(root.parent / "out")]),
    ("garments_import", lambda root: _import(root)),
]


@pytest.mark.parametrize("name, build", LOCKED, ids=[c[0] for c in LOCKED])
def test_a_second_run_on_one_out_is_refused_naming_the_holder(name, build, tmp_path, capsys):
    argv = build(tmp_path / "in")
    with out_lock(tmp_path / "out", "lgnprep test-holder"):
        before = _tree(tmp_path / "out")
        assert main(argv) == 2
        line = _one_line(capsys.readouterr().err, "in use by another run")
        assert f"pid {os.getpid()}" in line and "lgnprep test-holder" in line
        assert _tree(tmp_path / "out") == before


# ----- --out: an existing file, or a folder that cannot be written ---------------------------
#: Every command that writes into an ``--out`` folder, with the least arguments it parses.
STAGES = {
    "combine": ["combine", "lib"],
    "sample-fields": ["sample-fields", "outfits"],
    "render-views": ["render-views", "outfits"],
    "garments synth": ["garments", "synth"],
    "garments import": ["garments", "import", "g0.ply", "--category", "skirt"],
    "garments import-makehuman": ["garments", "import-makehuman", "x.mhclo"],
    "fields": ["fields", "g0.ply"],
    "export": ["export", "outfits"],
    "run": ["run", "pipeline.yaml"],
    "lgn train": ["lgn", "train", "shards"],
    "lgn infer": ["lgn", "infer", "--layers", "shirt", "--checkpoint", "c.pt"],
}


@pytest.mark.parametrize("command", list(STAGES))
def test_out_an_existing_file_is_one_line(command, tmp_path, capsys):
    target = tmp_path / "out"
    target.write_text("not a folder")
    assert _run(STAGES[command] + ["--out", str(target)]) == 2
    _one_line(capsys.readouterr().err, f"--out {target}: it is a file, not a folder")
    assert target.read_text() == "not a folder"


@pytest.mark.parametrize("command", ["combine", "fields", "lgn infer"])
def test_out_below_an_existing_file_is_one_line(command, tmp_path, capsys):
    (tmp_path / "file").write_text("not a folder")
    assert _run(STAGES[command] + ["--out", str(tmp_path / "file" / "out")]) == 2
    _one_line(capsys.readouterr().err, f"{tmp_path / 'file'}, above it, is a file, not a folder")


@pytest.fixture()
def read_only(tmp_path):
    """A folder this process cannot write: a read-only tmpfs as root (who writes through any
    mode bits), mode 0o555 otherwise."""
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)],
                      capture_output=True).returncode != 0:
        pytest.skip("a read-only tmpfs cannot be mounted here (needs mount rights)")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=False)


@pytest.mark.parametrize("command", list(STAGES))
def test_out_in_a_read_only_folder_is_one_line(command, read_only, capsys):
    for out, which in ((read_only, "it"), (read_only / "out", f"{read_only}, above it,")):
        assert _run(STAGES[command] + ["--out", str(out)]) == 2
        _one_line(capsys.readouterr().err, f"--out {out}: {which} cannot be written")
    assert not any(read_only.iterdir())


def test_a_write_refused_during_the_run_is_one_line(tmp_path, read_only, monkeypatch, capsys):
    """A folder that turns read-only after the check (here: the check told otherwise) ends the
    run with one line naming the file, exit 1."""
    _outfit(tmp_path / "in")
    monkeypatch.setattr("lgnprep.cli.common.os.access", lambda path, mode: True)
    assert main(["export", str(tmp_path / "in" / "outfits"), "--out", str(read_only)]) == 1
    err = capsys.readouterr().err
    line = _one_line(err, str(read_only))
    assert os.strerror(errno.EROFS if os.geteuid() == 0 else errno.EACCES).lower() in line


# ----- what combine writes stays readable ----------------------------------------------------
def test_an_outfit_json_over_its_reader_s_limit_is_not_written(tmp_path):
    meta = {"id": "o0000_rest", "layers": [{"mesh": "layer_00_body.ply", "source": "s" * (5 * 2**20)}]}
    with pytest.raises(LgnprepError, match="more than its reader accepts"):
        write_outfit(tmp_path, meta, [np.eye(3)], [np.array([[0, 1, 2]])])
    assert list(tmp_path.iterdir()) == []


def test_every_sampled_fabric_passes_its_check():
    from lgnprep.appearance.fabric import check_fabric

    for seed in range(300):
        fabric = sample_fabric(np.random.default_rng(seed))
        assert check_fabric(yaml.safe_load(yaml.safe_dump(fabric)), "garment.yaml") == fabric
