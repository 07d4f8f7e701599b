"""Files from strangers, round 2 (issue 38): garment files, size limits and the drape cache.

Each probe builds its tiny input under ``tmp_path/in`` beside a sentinel folder ``tmp_path/victim``,
runs one command and must end with the expected exit status and one line naming the file and the
cause, no traceback, and nothing outside ``--out`` (``tmp_path/out``) written or deleted. Every
refusal comes before the body model is built; the drape cache is tested with a fake simulation
that counts its calls.
"""

import json
import os
import zipfile

import numpy as np
import pytest
import yaml
from numpy.lib import format as npy_format

from lgnprep.cli import main
from lgnprep.geometry.shapes import open_tube
from lgnprep.io.checksum import sha256_file
from lgnprep.io.mesh import write_ply

#: The library garment's tube: V vertices, F faces.
V, F = (len(a) for a in open_tube(0.15, 0.4, 12, 4))


# ----- inputs -------------------------------------------------------------------------------
def _library(root, meta=None, skin=None, files=None):
    """A one-garment library ``root/lib/g0`` (a skirt tube with uv and pattern); ``meta``
    updates garment.yaml, ``skin`` the skinning arrays, ``files`` maps a file name to bytes or to
    a function of the folder that writes it."""
    folder = root / "lib" / "g0"
    folder.mkdir(parents=True)
    vertices, faces = open_tube(0.15, 0.4, 12, 4)
    write_ply(folder / "mesh.ply", vertices, faces)
    corners = vertices[faces][..., :2]
    np.save(folder / "uv.npy", corners.astype(np.float32))
    np.save(folder / "pattern.npy", corners)
    arrays = {"bones": np.zeros((len(vertices), 1), np.int64), "weights": np.ones((len(vertices), 1)),
              "bone_labels": np.array(["root"]), **(skin or {})}
    np.savez(folder / "skinning.npz", **arrays)
    for name, content in (files or {}).items():
        if callable(content):
            content(folder)
        else:
            (folder / name).write_bytes(content)
    data = {"id": "g0", "category": "skirt", "units": "m", "source": "test", "licence": "CC0-1.0", "body": {},
            "mesh": "mesh.ply", "pattern": "pattern.npy", "sha256": sha256_file(folder / "mesh.ply"), **(meta or {})}
    (folder / "garment.yaml").write_text(yaml.safe_dump(data))
    return ["garments", "show", str(root / "lib"), "--out", str(root.parent / "out" / "l.png")]


def _npy_header_only(path, descr, shape):
    """A .npy file whose header claims ``shape`` and that holds no data."""
    with open(path, "wb") as handle:
        npy_format.write_array_header_1_0(handle, {"descr": descr, "fortran_order": False, "shape": shape})


def _import(root, name, text=None, data=None, *flags):
    root.mkdir(parents=True, exist_ok=True)
    path = root / name
    if data is not None:
        path.write_bytes(data)
    else:
        path.write_text(text)
    return ["garments", "import", str(path), "--category", "shirt", "--sleeve", "long", "--out",
            str(root.parent / "out"), *flags]


def _faces(count):
    """An OBJ of one triangle repeated ``count`` times (4 bytes a face: fast to write)."""
    return "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + "f 1 2 3\n" * count


def _tube_obj():
    vertices, faces = open_tube(0.15, 0.4, 12, 4)
    return "".join(f"v {x} {y} {z}\n" for x, y, z in vertices) + "".join(f"f {a} {b} {c}\n" for a, b, c in faces + 1)


# ----- probes: (build(tmp_path/in) -> argv, exit statuses allowed, words the message holds) --
def p_import_ply_header_2m_faces(root):
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex 1000000\nproperty double x\n"
              "property double y\nproperty double z\nelement face 2000000\n"
              "property list uchar int vertex_indices\nend_header\n")
    return _import(root, "huge.ply", data=header.encode())


def p_import_obj_600k_faces(root):
    return _import(root, "many.obj", _faces(600_001))


def p_import_max_faces_flag_lowers(root):
    return _import(root, "tube.obj", _tube_obj(), None, "--max-faces", "10")


def p_import_gltf_buffer_outside(root):
    document = {"asset": {"version": "2.0"}, "buffers": [{"uri": "../../victim/secret.txt", "byteLength": 12}],
                "accessors": [{"count": 3}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}]}
    return _import(root, "g.gltf", json.dumps(document))


def p_import_fifo(root):
    argv = _import(root, "pipe.obj", "")
    (root / "pipe.obj").unlink()
    os.mkfifo(root / "pipe.obj")
    return argv


def p_library_mesh_header_huge(root):
    def huge(folder):
        (folder / "mesh.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
                                          b"property double y\nproperty double z\nelement face 9000000\n"
                                          b"property list uchar int vertex_indices\nend_header\n")
    return _library(root, files={"mesh.ply": huge})


def p_pattern_header_1e12(root):
    return _library(root, files={"pattern.npy": lambda f: _npy_header_only(f / "pattern.npy", "<f8", (10**12,))})


def p_pattern_header_huge_shape(root):
    shape = (10**6, 10**6, 2)
    return _library(root, files={"pattern.npy": lambda f: _npy_header_only(f / "pattern.npy", "<f8", shape)})


def p_pattern_strings(root):
    return _library(root, files={"pattern.npy": lambda f: np.save(f / "pattern.npy", np.full((F, 3, 2), "a"))})


def p_pattern_wrong_ndim(root):
    return _library(root, files={"pattern.npy": lambda f: np.save(f / "pattern.npy", np.zeros((F, 6)))})


def p_pattern_nan(root):
    def nan(folder):
        pattern = np.load(folder / "pattern.npy")
        pattern[5, 1, 0] = np.nan
        np.save(folder / "pattern.npy", pattern)
    return _library(root, files={"pattern.npy": nan})


def p_uv_strings(root):
    return _library(root, files={"uv.npy": lambda f: np.save(f / "uv.npy", np.full((F, 3, 2), "0.5"))})


def p_uv_object(root):
    return _library(root, files={"uv.npy": lambda f: np.save(f / "uv.npy", np.array([None] * 4, dtype=object))})


def p_uv_nan(root):
    def nan(folder):
        uv = np.load(folder / "uv.npy")
        uv[7] = np.nan
        np.save(folder / "uv.npy", uv)
    return _library(root, files={"uv.npy": nan})


def p_skinning_float_bones(root):
    return _library(root, skin={"bones": np.zeros((V, 1)) + 0.5})


def p_skinning_string_labels_as_bones(root):
    return _library(root, skin={"bones": np.full((V, 1), "root")})


def p_skinning_integer_labels(root):
    return _library(root, skin={"bone_labels": np.array([7])})


def p_skinning_3d_weights(root):
    return _library(root, skin={"weights": np.ones((V, 1, 1))})


def p_skinning_header_huge(root):
    def huge(folder):
        with zipfile.ZipFile(folder / "skinning.npz", "w") as archive:
            with archive.open("weights.npy", "w") as handle:
                np.save(handle, np.ones((V, 1)))
            with archive.open("bone_labels.npy", "w") as handle:
                np.save(handle, np.array(["root"]))
            with archive.open("bones.npy", "w") as handle:
                npy_format.write_array_header_1_0(handle, {"descr": "<i8", "fortran_order": False,
                                                           "shape": (V, 10**9)})
    return _library(root, files={"skinning.npz": huge})


def p_skinning_negative_weights(root):
    weights = np.ones((V, 2)) * [1.5, -0.5]
    return _library(root, skin={"bones": np.zeros((V, 2), np.int64), "weights": weights})


def p_skinning_nan_weights(root):
    weights = np.ones((V, 1))
    weights[9] = np.nan
    return _library(root, skin={"weights": weights})


def p_skinning_weights_not_normalised(root):
    return _library(root, skin={"weights": np.full((V, 1), 0.25)})


def p_skinning_bad_zip(root):
    return _library(root, files={"skinning.npz": b"PK\x03\x04 this is no zip archive"})


def p_skinning_truncated(root):
    def truncate(folder):
        data = (folder / "skinning.npz").read_bytes()
        (folder / "skinning.npz").write_bytes(data[: len(data) // 2])
    return _library(root, files={"skinning.npz": truncate})


def p_mhclo_float_indices(root):
    rows = {"indices": np.zeros((V, 3)) + 0.5, "weights": np.ones((V, 3)) / 3, "offsets": np.zeros((V, 3)),
            "scale_refs": np.array([[0, 1, 1.0]] * 3)}
    return _library(root, files={"mhclo.npz": lambda f: np.savez(f / "mhclo.npz", **rows)})


def p_mhclo_index_out_of_range(root):
    rows = {"indices": np.full((V, 3), 50_000), "weights": np.ones((V, 3)) / 3, "offsets": np.zeros((V, 3)),
            "scale_refs": np.array([[0, 1, 1.0]] * 3)}
    return _library(root, files={"mhclo.npz": lambda f: np.savez(f / "mhclo.npz", **rows)})


def p_mhclo_bad_zip(root):
    return _library(root, files={"mhclo.npz": b"not a zip at all"})


def _drape(**settings):
    return {"cloth": {"config": {"edge_m": 0.02, "drape": settings}}}


def p_drape_max_seconds_huge(root):
    return _library(root, meta=_drape(max_seconds=1e9))


def p_drape_fps_string(root):
    return _library(root, meta=_drape(fps="60"))


def p_drape_unknown_key(root):
    return _library(root, meta=_drape(frames=10**9))


def p_drape_solver_steps(root):
    return _library(root, meta=_drape(max_seconds=60, fps=1000, substeps=100))


def p_drape_stretch_triple(root):
    return _library(root, meta=_drape(stretch_ke=[1.0, 2.0]))


PROBES = [
    (p_import_ply_header_2m_faces, (2,), "at least 2,000,000 faces"),
    (p_import_obj_600k_faces, (2,), "--max-faces N raises it"),
    (p_import_max_faces_flag_lowers, (2,), "more than a mesh may have here (10;"),
    (p_import_gltf_buffer_outside, (2,), "leaves its folder"),
    (p_import_fifo, (2,), "not a regular file"),
    (p_library_mesh_header_huge, (2,), "at least 9,000,000 faces"),
    (p_pattern_header_1e12, (2,), f"pattern.npy: shape (1000000000000,) float64, expected ({F}, 3, 2)"),
    (p_pattern_header_huge_shape, (2,), "pattern.npy: shape (1000000, 1000000, 2) float64"),
    (p_pattern_strings, (2,), f"pattern.npy: ({F}, 3, 2) <U1 holds text values, expected float"),
    (p_pattern_wrong_ndim, (2,), f"pattern.npy: shape ({F}, 6) float64, expected ({F}, 3, 2)"),
    (p_pattern_nan, (2,), "pattern.npy: 1 faces have NaN or infinite pattern coordinates (first: face 5)"),
    (p_uv_strings, (2,), f"uv.npy: ({F}, 3, 2) <U3 holds text values"),
    (p_uv_object, (2,), "uv.npy: a Python-object array"),
    (p_uv_nan, (2,), "uv.npy: 1 faces have NaN or infinite texture coordinates (first: face 7)"),
    (p_skinning_float_bones, (2,), f"skinning.npz: array 'bones': ({V}, 1) float64 holds float values, expected "
                                   "integer"),
    (p_skinning_string_labels_as_bones, (2,), f"skinning.npz: array 'bones': ({V}, 1) <U4 holds text values"),
    (p_skinning_integer_labels, (2,), "skinning.npz: array 'bone_labels': (1,) int64 holds integer values, "
                                      "expected text"),
    (p_skinning_3d_weights, (2,), f"skinning.npz: array 'weights': shape ({V}, 1, 1) float64, expected ({V}, 1..64)"),
    (p_skinning_header_huge, (2,), f"array 'bones': shape ({V}, 1000000000) int64"),
    (p_skinning_negative_weights, (2,), f"skinning.npz: {V} vertices have negative skinning weights (first: vertex 0)"),
    (p_skinning_nan_weights, (2,), "skinning.npz: 1 vertices have NaN or infinite skinning weights (first: vertex 9)"),
    (p_skinning_weights_not_normalised, (2,), f"skinning.npz: the skinning weights of {V} vertices do not sum to 1"),
    (p_skinning_bad_zip, (2,), "skinning.npz: not a readable .npz archive (BadZipFile"),
    (p_skinning_truncated, (2,), "skinning.npz: not a readable .npz archive"),
    (p_mhclo_float_indices, (2,), f"mhclo.npz: array 'indices': ({V}, 3) float64 holds float values, expected integer"),
    (p_mhclo_index_out_of_range, (2,), "mhclo.npz: indices outside the base mesh's 0..19157"),
    (p_mhclo_bad_zip, (2,), "mhclo.npz: not a readable .npz archive (BadZipFile"),
    (p_drape_max_seconds_huge, (2,), "key 'cloth.config.drape': key 'max_seconds': 1000000000.0 is outside the "
                                     "allowed range [0.1, 60]"),
    (p_drape_fps_string, (2,), "key 'fps': expected an integer, got '60'"),
    (p_drape_unknown_key, (2,), "key 'cloth.config.drape': unknown keys frames"),
    (p_drape_solver_steps, (2,), "6,000,000 solver steps, more than a drape may take"),
    (p_drape_stretch_triple, (2,), "key 'stretch_ke': expected a list of three numbers"),
]


def _tree(folder):
    """``{relative path: bytes}`` of every file under ``folder``."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("probe, statuses, words", PROBES, ids=[p[0].__name__[2:] for p in PROBES])
def test_probe(probe, statuses, words, tmp_path, capsys):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "secret.txt").write_text("do not touch")
    argv = probe(tmp_path / "in")
    before = _tree(victim), _tree(tmp_path / "in")
    atimes = {p: p.stat().st_atime_ns for p in victim.iterdir()}  # a read of the sentinel moves its atime
    status = main(argv)
    assert {p: p.stat().st_atime_ns for p in victim.iterdir()} == atimes, "the sentinel was read"
    captured = capsys.readouterr()
    output = captured.out + captured.err
    assert status in statuses, output[-2000:]
    assert words in output, output[-2000:]
    assert "Traceback" not in output
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1 and len(lines[0]) < 600, captured.err[-2000:]
    assert str(tmp_path / "in") in lines[0], "the message names the file"
    assert (_tree(victim), _tree(tmp_path / "in")) == before, "an input or something outside --out was changed"
    for entry in tmp_path.iterdir():
        assert entry.name in ("victim", "in", "out"), f"{entry} written outside --out"
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.ply"))


def test_max_faces_raises_the_limit(tmp_path, capsys):
    """With ``--max-faces`` above the mesh's 600,001 faces the header check passes: the import
    goes on to the next check (an open triangle fan has one opening, a long-sleeved shirt four)."""
    argv = _import(tmp_path / "in", "many.obj", _faces(600_001))
    assert main(argv) == 2
    assert "more than a mesh may have" in capsys.readouterr().err
    assert main(argv + ["--max-faces", "700000"]) == 2
    err = capsys.readouterr().err
    assert "more than a mesh may have" not in err and "many.obj" in err and "Traceback" not in err
    assert main(argv + ["--max-faces", "1000000000"]) == 2
    assert "--max-faces 1000000000: outside the allowed range [1, 5,000,000]" in capsys.readouterr().err


# ----- skinning labels against the body's skeleton ------------------------------------------
def test_bone_labels_must_be_the_bodys(tmp_path):
    """The labels are compared where the body is at hand, before any vertex is posed."""
    from types import SimpleNamespace

    from lgnprep.errors import LgnprepError
    from lgnprep.garments.library import load_garment
    from lgnprep.outfits.posing import dress_garment

    _library(tmp_path / "in", skin={"bone_labels": np.array(["root"])})
    garment = load_garment(tmp_path / "in" / "lib" / "g0")
    body = SimpleNamespace(bone_labels=["root", "spine"])
    bodies = SimpleNamespace(get=lambda phenotype, pose: body)
    with pytest.raises(LgnprepError) as refused:
        dress_garment(garment, {}, "rest", bodies)
    message = str(refused.value)
    assert "skinning.npz: bone_labels are not the body's skeleton (1 bones, the body has 2" in message
    assert str(tmp_path / "in" / "lib" / "g0") in message and "\n" not in message


def test_repeated_bone_labels_are_refused(tmp_path, capsys):
    argv = _library(tmp_path / "in", skin={"bones": np.zeros((V, 1), np.int64),
                                           "bone_labels": np.array(["root", "root"])})
    assert main(argv) == 2
    assert "skinning.npz: bone_labels repeat a name" in capsys.readouterr().err


# ----- the drape cache: checked before use, replaced when bad, kept when unwritable ---------
@pytest.fixture()
def fake_drape(tmp_path, monkeypatch):
    """The drape with a fake simulation (it lowers the cloth by 1 cm: every edge keeps its length,
    as a real drape keeps the pattern's) and a cache in ``tmp_path/cache``; ``calls`` counts the
    simulations."""
    from lgnprep.garments import drape

    monkeypatch.setenv("LGNPREP_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(drape, "engine_version", lambda: "fake engine")
    monkeypatch.setattr(drape, "_UNWRITABLE", set())
    calls = []

    def simulate(vertices, faces, pattern, pinned, body_vertices, body_faces, settings, log):
        calls.append(1)
        report = {"engine": "fake", "device": "cpu", "settled": True, "simulated_seconds": 1.0,
                  "settled_fraction": 1.0, "speed_at_stop_m_s": {"median": 0.0, "p95": 0.0, "max": 0.0},
                  "wall_seconds": 0.1, "setup_seconds": 0.0, "seconds_per_simulated_second": 0.1,
                  "pinned_vertices": int(len(pinned)), "seam_edges": 0, "settings": settings.as_dict()}
        return vertices - [0.0, 0.01, 0.0], report

    monkeypatch.setattr(drape, "simulate", simulate)
    # a flat 4 x 4 grid in the z = 0 plane: its pattern is its own x, y (stretch exactly 1)
    xs, ys = np.meshgrid(np.linspace(0, 0.3, 4), np.linspace(0, 0.3, 4))
    vertices = np.stack([xs.ravel(), ys.ravel(), np.zeros(16)], axis=1)
    quads = [(4 * r + c, 4 * r + c + 1, 4 * r + c + 5, 4 * r + c + 4) for r in range(3) for c in range(3)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], np.int64)
    cloth = (vertices, faces, vertices[faces][..., :2], np.zeros(0, np.int64), vertices + [0, 0, 1], faces)

    def run():
        return drape.drape(*cloth)

    return drape, run, calls


def _entry(drape):
    (path,) = (drape.drape_cache_dir()).glob("*.npz")
    with np.load(path) as data:
        return path, {k: data[k] for k in data.files}


def _truncate(drape, path, arrays):
    path.write_bytes(path.read_bytes()[:300])


def _vertices_as_text(drape, path, arrays):
    np.savez(path, **dict(arrays, vertices=arrays["vertices"].astype(str)))


def _widened(drape, path, arrays):
    np.savez(path, **dict(arrays, vertices=arrays["vertices"] * 1.5))


def _widened_digest_forged(drape, path, arrays):
    report = json.loads(arrays["report"].tobytes())
    key = str(arrays["key"])
    faces = np.zeros(int(arrays["face_count"]))
    np.savez(path, **drape.entry_arrays(key, arrays["vertices"] * 1.5, faces, report))


def _report_types(drape, path, arrays):
    report = dict(json.loads(arrays["report"].tobytes()), settled="yes")
    np.savez(path, **drape.entry_arrays(str(arrays["key"]), arrays["vertices"], np.zeros(18), report))


def _nan_vertices(drape, path, arrays):
    vertices = arrays["vertices"].copy()
    vertices[3] = np.nan
    report = json.loads(arrays["report"].tobytes())
    np.savez(path, **drape.entry_arrays(str(arrays["key"]), vertices, np.zeros(18), report))


def _old_format(drape, path, arrays):
    np.savez(path, vertices=arrays["vertices"], report=arrays["report"].tobytes().decode())


def _fewer_vertices(drape, path, arrays):
    report = json.loads(arrays["report"].tobytes())
    np.savez(path, **drape.entry_arrays(str(arrays["key"]), arrays["vertices"][:-1], np.zeros(18), report))


@pytest.mark.parametrize("damage, words", [
    (_truncate, "not a readable .npz archive"),
    (_vertices_as_text, "array 'vertices': (16, 3) <U"),
    (_widened, "its sha256 does not match its content"),
    (_widened_digest_forged, "its edges are 1.50 times the pattern's"),
    (_report_types, "report key 'settled': expected bool, got 'yes'"),
    (_nan_vertices, "NaN or infinite positions"),
    (_old_format, "missing arrays key, face_count, digest"),
    (_fewer_vertices, "array 'vertices': shape (15, 3) float64, expected (16, 3)"),
], ids=lambda value: getattr(value, "__name__", "")[1:])
def test_a_bad_drape_cache_entry_is_simulated_again_and_replaced(fake_drape, damage, words, capsys):
    drape, run, calls = fake_drape
    first, report = run()
    assert report["cache"] == "miss" and len(calls) == 1
    again, report = run()
    assert report["cache"] == "hit" and len(calls) == 1 and np.array_equal(again, first)
    path, arrays = _entry(drape)
    capsys.readouterr()
    damage(drape, path, arrays)
    redone, report = run()
    err = capsys.readouterr().err
    assert report["cache"] == "miss" and len(calls) == 2, "the damaged entry was used"
    assert np.array_equal(redone, first)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and str(path) in lines[0]
    assert lines[0].endswith("simulated again and replaced")
    assert "Traceback" not in err
    assert run()[1]["cache"] == "hit" and len(calls) == 2, "the entry was not replaced"


def test_an_unwritable_drape_cache_warns_once_and_keeps_the_drape(fake_drape, capsys):
    drape, run, calls = fake_drape
    folder = drape.drape_cache_dir()
    folder.mkdir(parents=True)
    folder.chmod(0o555)
    if os.access(folder, os.W_OK):  # root writes into read-only folders: a file in the folder's place
        folder.chmod(0o755)
        folder.rmdir()
        folder.write_text("not a folder")
    try:
        first, report = run()
        second, again = run()
    finally:
        if folder.is_dir():
            folder.chmod(0o755)
    err = capsys.readouterr().err
    assert report["cache"] == again["cache"] == "not written" and len(calls) == 2
    assert np.array_equal(first, second) and first.shape == (16, 3)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and f"{folder}: the drape cache cannot be written" in lines[0], err
    assert not folder.is_dir() or list(folder.iterdir()) == []
