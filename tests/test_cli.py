import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import trimesh

from lgnprep.cli import main
from lgnprep.geometry import mesh_topology


def test_fields_builtin_writes_mesh_figure_summary(tmp_path, capsys):
    assert main(["fields", "--builtin", "tube", "--out", str(tmp_path), "--resolution", "48"]) == 0
    printed = capsys.readouterr().out
    assert "2 boundary loops" in printed and "genus 0" in printed
    closed = trimesh.load(tmp_path / "tube_watertight.ply", process=False)
    assert mesh_topology(np.asarray(closed.faces)).is_closed
    png = (tmp_path / "tube_fields.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((tmp_path / "tube_summary.json").read_text())
    assert summary["boundary_loops"] == 2 and summary["watertight_components"] == 1
    assert summary["watertight_faces"] == len(closed.faces)
    assert not list(tmp_path.glob(".*tmp*"))  # atomic writes leave no temporaries


def test_fields_of_a_file_with_units(tmp_path):
    from lgnprep.geometry.shapes import open_tube

    vertices, faces = open_tube()
    mesh_path = tmp_path / "tube_cm.obj"
    trimesh.Trimesh(vertices * 100, faces, process=False).export(mesh_path)
    out = tmp_path / "out"
    assert main(["fields", str(mesh_path), "--units", "cm", "--out", str(out), "--resolution", "40"]) == 0
    summary = json.loads((out / "tube_cm_summary.json").read_text())
    assert 0.9 * np.pi * 0.01 * 0.4 < summary["watertight_volume_m3"] < 1.1 * np.pi * 0.01 * 0.4


def test_bad_input_exits_2_naming_the_file(tmp_path, capsys):
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nv 1 0 0\nf 1 2 5\n")
    assert main(["fields", str(broken), "--out", str(tmp_path / "o")]) == 2
    error = capsys.readouterr().err
    assert "broken.obj" in error and "does not exist" in error
    assert main(["fields", str(tmp_path / "none.ply"), "--out", str(tmp_path / "o")]) == 2
    assert "none.ply: no such file" in capsys.readouterr().err


def test_console_scripts_are_installed():
    scripts = Path(sys.executable).parent
    for script in ("lgnprep", "lgn"):
        result = subprocess.run(
            [str(scripts / script), "--version"], capture_output=True, text=True, check=True
        )
        assert result.stdout.startswith(f"{script} ")


def test_garments_synth_and_show(tmp_path, anny_available, capsys):
    library = tmp_path / "lib"
    assert main(["garments", "synth", "--out", str(library), "--seed", "1", "--spacing", "0.02", "--no-drape"]) == 0
    assert len(list(library.glob("*/garment.yaml"))) == 12
    assert main(["garments", "show", str(library)]) == 0
    assert (library / "library.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["garments", "import", str(tmp_path / "missing.obj"), "--category", "shirt",
                 "--sleeve", "short", "--out", str(library)]) == 2
    assert "missing.obj: no such file" in capsys.readouterr().err


def _one_line(capsys):
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1, error
    return error


def test_geometry_refusals_are_one_line_exit_2(tmp_path, capsys):
    out = str(tmp_path / "o")
    assert main(["fields", "--builtin", "tube", "--out", out, "--resolution", "10"]) == 2
    assert "builtin:tube: resolution must be at least 17, got 10" in _one_line(capsys)
    flat = tmp_path / "flat.obj"  # an open square encloses nothing: no W = 0.5 surface
    flat.write_text("v 0 0 0\nv 0.3 0 0\nv 0.3 0.3 0\nv 0 0.3 0\nf 1 2 3\nf 1 3 4\n")
    assert main(["fields", str(flat), "--out", out, "--resolution", "24"]) == 2
    assert "flat.obj: " in (line := _one_line(capsys)) and "nothing is enclosed" in line
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 0\nv nan 0 0\nv 0 0.3 0\nf 1 2 3\n")
    assert main(["fields", str(nan), "--out", out]) == 2
    assert "nan.obj" in _one_line(capsys)


def test_runner_flags_are_checked(tmp_path, capsys):
    import pytest

    with pytest.raises(SystemExit) as done:
        main(["sample-fields", str(tmp_path), "--shard", "5/3"])
    assert done.value.code == 2
    assert "--shard '5/3': expected i/n with 0 <= i < n" in capsys.readouterr().err
    assert main(["sample-fields", str(tmp_path / "none"), "--out", str(tmp_path / "s")]) == 2
    assert "none: no such folder" in _one_line(capsys)
