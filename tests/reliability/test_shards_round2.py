"""Files from strangers, round 2 (issue 38): shards that point elsewhere, sizes declared but not
stored, damaged values, manifests, checkpoints, cameras, predictions and concurrent runs.

As in ``test_probes.py``: each case builds its input under ``tmp_path/in`` and ``tmp_path/out``
beside a sentinel folder ``tmp_path/victim``, runs one command, and must end with the expected
exit status and one line naming the file and the cause, with no traceback, and nothing in the
victim folder read or changed. A hostile shard is the project's own shard, changed with h5py and
its attribute digest computed again, so that only the new checks can catch it.
"""

import json
import os
import shutil
import subprocess
import sys
from dataclasses import replace

import h5py
import numpy as np
import pytest

from lgnprep.cli import main
from lgnprep.io.shards import DIGEST, _create, attributes_digest, outfit_ids, root_attributes, write_shard
from tests.reliability.test_probes import _outfit, _sample, _tree

OUTFIT = "o0000_rest"
SHARD = "fields-00000-of-00001.h5"


@pytest.fixture(scope="module")
def sampled(tmp_path_factory):
    """The sleeve outfit and its field shard, sampled once: ``(root)`` with ``in/`` and ``out/``."""
    root = tmp_path_factory.mktemp("sampled")
    _outfit(root / "in")
    assert main(_sample(root / "in")) == 0
    return root


@pytest.fixture()
def case(sampled, tmp_path):
    """A fresh copy of the sampled input and shard, and an empty victim folder with a sentinel."""
    shutil.copytree(sampled / "in", tmp_path / "in")
    shutil.copytree(sampled / "out", tmp_path / "out")
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "secret.txt").write_text("do not touch")
    return tmp_path


def _one_error_line(output):
    lines = [line for line in output.splitlines() if "error:" in line]
    assert len(lines) == 1, output[-2000:]
    assert "Traceback" not in output
    return lines[0]


# ----- hostile shards: (change(group, victim) on the outfit's sdf/ group, words) ------------
def _points_shape(group):
    return group["points"].shape


def h_external_link(group, victim):
    shape = _points_shape(group)
    with h5py.File(victim / "points.h5", "w") as other:
        other["points"] = np.full(shape, 0.5, np.float32)
    del group["points"]
    group["points"] = h5py.ExternalLink(str(victim / "points.h5"), "/points")


def h_external_storage(group, victim):
    shape = _points_shape(group)
    (victim / "raw.bin").write_bytes(np.full(shape, 0.25, np.float32).tobytes())
    del group["points"]
    group.create_dataset("points", shape=shape, dtype=np.float32,
                         external=[(str(victim / "raw.bin"), 0, int(np.prod(shape)) * 4)])


def h_external_fifo(group, victim):
    shape = _points_shape(group)
    os.mkfifo(victim / "pipe")
    del group["points"]
    group.create_dataset("points", shape=shape, dtype=np.float32,
                         external=[(str(victim / "pipe"), 0, int(np.prod(shape)) * 4)])


def h_virtual_missing_source(group, victim):
    shape = _points_shape(group)
    layout = h5py.VirtualLayout(shape=shape, dtype=np.float32)
    layout[:] = h5py.VirtualSource(str(victim / "missing.h5"), "points", shape=shape)
    del group["points"]
    group.create_virtual_dataset("points", layout)


def h_soft_link(group, victim):
    del group["points"]
    group["points"] = h5py.SoftLink(group.parent.name + "/gif/points")


def h_extra_dataset(group, victim):
    group.create_dataset("notes", data=np.zeros(4, np.float32))


def h_declared_huge(group, victim):
    del group["points"]
    group.create_dataset("points", shape=(10**11, 3), dtype=np.float32)  # declared, nothing stored


def h_declared_not_stored(group, victim):
    shape = _points_shape(group)
    del group["points"]
    group.create_dataset("points", shape=shape, dtype=np.float32, chunks=(min(shape[0], 4096), 3))


def h_wrong_dtype(group, victim):
    values = group["values"][()]
    del group["values"]
    _create(group, "values", values.astype(np.float64))


def h_link_cycle(group, victim):
    group["loop"] = group.parent  # a hard link from sdf/ back to its outfit


def h_nan_values(group, victim):
    values = group["values"][()]
    values[::7, 0] = np.nan
    del group["values"]
    _create(group, "values", values)


HOSTILE = [
    (h_external_link, "external link"),
    (h_external_storage, "external storage"),
    (h_external_fifo, "external storage"),
    (h_virtual_missing_source, "virtual dataset"),
    (h_soft_link, "soft link"),
    (h_extra_dataset, "not in the shard schema"),
    (h_declared_huge, "more than a shard may hold"),
    (h_declared_not_stored, "chunks"),
    (h_wrong_dtype, "the schema's is float32"),
    (h_link_cycle, "not in the shard schema"),
    (h_nan_values, "non-finite"),
]


def _make_hostile(root, change):
    """Change the shard under ``root/out`` with ``change`` and sign its attributes again."""
    shard = root / "out" / SHARD
    with h5py.File(shard, "r+") as handle:
        change(handle[f"outfits/{OUTFIT}/sdf"], root / "victim")
        handle.attrs[DIGEST] = attributes_digest(handle)
    return shard


def _views_shard(folder):
    """A one-view shard of the outfit beside its field shard (written by the project's writer):
    with it, ``lgn train`` would train on the field shard."""
    with h5py.File(folder / SHARD, "r") as handle:
        group = handle[f"outfits/{OUTFIT}"]
        meta = json.loads(group.attrs["outfit_json"])
        names, categories = json.loads(group.attrs["layer_names"]), json.loads(group.attrs["layer_categories"])
    n, size = len(names), 16
    image = np.zeros((1, size, size, 3), np.uint8)
    masks = np.zeros((1, n, size, size), bool)
    result = {"meta": meta, "seed": 0, "layer_names": names, "layer_categories": categories, "rgb": image,
              "normal_front": image, "normal_back": image, "segmentation": np.zeros((1, size, size), np.uint8),
              "mask_complete": masks, "mask_visible": masks, "mask_indicator": masks,
              "depth": np.full((1, size, size), np.inf, np.float32), "calib": np.eye(4, dtype=np.float32)[None],
              "azimuth_deg": np.zeros(1, np.float32)}
    from lgnprep.render.views import DATASETS

    write_shard(folder / "views-00000-of-00001.h5", [result], root_attributes("views", "x", 1, 0),
                DATASETS, prefix="views/")


def _inspect(root, shard):
    return ["lgnprep", "inspect", str(shard)]


def _train(root, shard):
    _views_shard(shard.parent)
    return ["lgn", "train", str(shard.parent), "--config", "tiny", "--out", str(root / "out" / "run"),
            "--max-steps", "1"]


def _verify(root, shard):
    from lgnprep.io import manifest

    manifest.record(root / "out" / "data_manifest.yaml", "sample-fields", [shard])
    return ["lgnprep", "manifest", "verify", str(root / "out" / "data_manifest.yaml")]


#: command -> (argv builder, exit status); ``manifest verify`` checks a shard's layout, not its values
COMMANDS = {"inspect": (_inspect, 2), "train": (_train, 2), "verify": (_verify, 1)}


def _run(argv, cwd, capsys, blocking=False):
    """``(status, output)`` of a command: in this process, or, for an input that would block a
    regression forever (a FIFO), in a subprocess with a timeout."""
    if not blocking:
        from lgnprep.cli.lgn import main as lgn

        status = (lgn if argv[0] == "lgn" else main)(argv[1:])
        captured = capsys.readouterr()
        return status, captured.out + captured.err
    module = "lgnprep.cli.lgn" if argv[0] == "lgn" else "lgnprep"
    try:
        result = subprocess.run([sys.executable, "-m", module, *argv[1:]], capture_output=True, text=True,
                                timeout=120, cwd=cwd)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{' '.join(argv[:3])} blocked (a FIFO was opened)")
    return result.returncode, result.stdout + result.stderr


CASES = [(change, words, command) for change, words in HOSTILE for command in COMMANDS
         if not (change is h_nan_values and command == "verify")]


@pytest.mark.parametrize("change, words, command", CASES, ids=[f"{c[0].__name__[2:]}-{c[2]}" for c in CASES])
def test_a_hostile_shard_is_refused_before_its_data_is_read(case, change, words, command, capsys):
    shard = _make_hostile(case, change)
    build, expected = COMMANDS[command]
    argv = build(case, shard)
    before = _tree(case / "victim")
    status, output = _run(argv, case, capsys, blocking=change is h_external_fifo)
    assert status == expected, output[-2000:]
    assert "Traceback" not in output
    if command == "verify":
        (line,) = [line for line in output.splitlines() if str(shard) in line and "problems" not in line]
    else:
        line = _one_error_line(output)
    assert str(shard) in line and words in line, line
    assert len(line) < 600
    assert _tree(case / "victim") == before, "something outside --out was written or deleted"
    assert sorted(p.name for p in case.iterdir()) == ["in", "out", "victim"]


@pytest.mark.parametrize("change", [h_external_link, h_external_storage, h_external_fifo, h_virtual_missing_source,
                                    h_declared_not_stored, h_nan_values],
                         ids=["external_link", "external_storage", "external_fifo", "virtual_missing_source",
                              "declared_not_stored", "nan_values"])
def test_a_hostile_shard_is_not_complete_and_the_rerun_rewrites_it(case, change, capsys):
    shard = _make_hostile(case, change)
    before = _tree(case / "victim")
    status, output = _run(["lgnprep", *_sample(case / "in")], case, capsys, blocking=change is h_external_fifo)
    assert status == 0, output[-2000:]
    assert "1 to write, 0 complete" in output
    assert _tree(case / "victim") == before
    assert main(["inspect", str(shard)]) == 0


def test_inspect_writes_no_picture_unless_asked(case, capsys):
    shard = case / "out" / SHARD
    before = sorted(p.name for p in shard.parent.iterdir())
    assert main(["inspect", str(shard)]) == 0
    assert sorted(p.name for p in shard.parent.iterdir()) == before
    assert "wrote" not in capsys.readouterr().out
    assert main(["inspect", str(shard), "--png", str(case / "out" / "slice.png")]) == 0
    assert (case / "out" / "slice.png").stat().st_size > 1000


def _with_nan(folder, config, seed, timings):
    from lgnprep.fields.sample import sample_outfit

    result = sample_outfit(folder, config, seed, timings)
    result["sdf/values"][3, 1] = np.nan
    return result


def test_sample_fields_refuses_non_finite_values_before_writing(case, monkeypatch, capsys):
    import lgnprep.fields.stage as stage

    monkeypatch.setattr(stage, "FIELDS", replace(stage.FIELDS, work=_with_nan))
    shutil.rmtree(case / "out")
    assert main(_sample(case / "in")) == 1
    out = capsys.readouterr().out
    (line,) = [line for line in out.splitlines() if "failed:" in line and OUTFIT in line]
    assert "sdf/values" in line and "non-finite" in line
    assert outfit_ids(case / "out" / SHARD) == []  # the shard records the failure, without the outfit


# ----- manifests -----------------------------------------------------------------------------
def _manifest_entry(root, path_text, size=1):
    root.mkdir(parents=True, exist_ok=True)
    (root / "data_manifest.yaml").write_text(json.dumps(
        {"schema_version": 1, "inputs": {}, "outputs": {"x": [{"path": path_text, "sha256": "0" * 64, "bytes": size}]}}))
    return ["manifest", "verify", str(root / "data_manifest.yaml")]


@pytest.mark.parametrize("path_text, words", [("a\0b.h5", "NUL byte"), ("d/" * 2500 + "x", "characters long"),
                                               ("x" * 300, "longer than 255")],
                         ids=["nul_byte", "5000_characters", "long_component"])
def test_a_manifest_path_no_system_can_open_is_one_problem(tmp_path, path_text, words, capsys):
    argv = _manifest_entry(tmp_path / "out", path_text)
    assert main(argv) == 1
    captured = capsys.readouterr()
    (line,) = [line for line in captured.out.splitlines() if words in line]
    assert "not checked" in line and len(line) < 400
    assert "Traceback" not in captured.out + captured.err


def test_manifest_verify_compares_the_size_before_hashing(tmp_path, monkeypatch, capsys):
    import lgnprep.io.manifest as manifest

    argv = _manifest_entry(tmp_path / "out", "big.bin", size=10)
    (tmp_path / "out" / "big.bin").write_bytes(bytes(2**20))

    def never(path):
        raise AssertionError(f"{path} was hashed")

    monkeypatch.setattr(manifest, "sha256_file", never)
    assert main(argv) == 1
    out = capsys.readouterr().out
    assert "1,048,576 bytes, the manifest records 10; not hashed" in out


# ----- the net: checkpoints, cameras, predictions ------------------------------------------
@pytest.fixture(scope="module")
def network(tmp_path_factory):
    """A tiny-preset checkpoint and a 32-px image with its segmentation: ``(folder, state)``."""
    torch = pytest.importorskip("torch")
    from PIL import Image

    from lgnprep.config import load_config, preset_path
    from lgnprep.net.model import LayeredGarmentNet

    folder = tmp_path_factory.mktemp("network")
    config = load_config(preset_path("tiny"))
    torch.manual_seed(0)
    model = LayeredGarmentNet(config.model)
    state = {"config": config.net_dict(), "model": model.state_dict()}
    torch.save(state, folder / "good.pt")
    Image.fromarray(np.full((32, 32, 3), 128, np.uint8)).save(folder / "image.png")
    labels = np.zeros((32, 32), np.uint8)
    labels[8:24, 8:24] = 3  # a shirt
    Image.fromarray(labels).save(folder / "seg.png")
    return folder, state


def _infer_argv(folder, root, checkpoint, calib=None):
    argv = ["infer", str(folder / "image.png"), "--seg", str(folder / "seg.png"), "--layers", "shirt",
            "--checkpoint", str(checkpoint), "--out", str(root / "out"), "--resolution", "8"]
    return argv + (["--calib", str(calib)] if calib is not None else [])


def c_nan_weights(state, torch):
    state["model"] = {k: (v.clone().fill_(float("nan")) if v.is_floating_point() else v)
                      for k, v in state["model"].items()}


def c_model_too_wide(state, torch):
    state["config"] = dict(state["config"], model=dict(state["config"]["model"], width=100_000))


def c_missing_weights(state, torch):
    state["model"] = dict(list(state["model"].items())[1:])


def c_unknown_weights(state, torch):
    state["model"] = dict(state["model"], **{"extra.weight": torch.zeros(3)})


def c_weights_of_another_shape(state, torch):
    key = next(k for k, v in state["model"].items() if v.ndim == 4)
    state["model"] = dict(state["model"], **{key: torch.zeros(1, 1, 1, 1)})


CHECKPOINTS = [
    (c_nan_weights, "hold NaN or inf"),
    (c_model_too_wide, "allowed range"),
    (c_missing_weights, "tensors missing"),
    (c_unknown_weights, "1 unknown"),
    (c_weights_of_another_shape, "the model's is"),
]


@pytest.mark.parametrize("change, words", CHECKPOINTS, ids=[c[0].__name__[2:] for c in CHECKPOINTS])
def test_a_bad_checkpoint_is_one_line(network, tmp_path, change, words, capsys):
    import torch

    from lgnprep.cli.lgn import main as lgn

    folder, good = network
    state = {"config": dict(good["config"]), "model": dict(good["model"])}
    change(state, torch)
    (tmp_path / "in").mkdir()
    torch.save(state, tmp_path / "in" / "bad.pt")
    status = lgn(_infer_argv(folder, tmp_path, tmp_path / "in" / "bad.pt"))
    captured = capsys.readouterr()
    line = _one_error_line(captured.out + captured.err)
    assert status == 2
    assert str(tmp_path / "in" / "bad.pt") in line and words in line, line
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").glob("*.ply"))


def _calib(array, allow_pickle=False):
    def build(path):
        np.save(path, array, allow_pickle=allow_pickle)
    return build


CALIBS = [
    (_calib(np.eye(3)), "expected a 4x4 camera matrix"),
    (_calib(np.zeros((4, 4))), "singular"),
    (_calib(np.diag([1.0, 1.0, np.nan, 1.0])), "NaN or inf"),
    (_calib(np.array([{"a": 1}], dtype=object), allow_pickle=True), "not a .npy array of numbers"),
]


@pytest.mark.parametrize("build, words", CALIBS, ids=["shape_3x3", "singular", "nan", "pickled_object"])
def test_a_bad_calib_file_is_one_line(network, tmp_path, build, words, capsys):
    from lgnprep.cli.lgn import main as lgn

    folder, _ = network
    (tmp_path / "in").mkdir()
    build(tmp_path / "in" / "calib.npy")
    status = lgn(_infer_argv(folder, tmp_path, folder / "good.pt", tmp_path / "in" / "calib.npy"))
    captured = capsys.readouterr()
    line = _one_error_line(captured.out + captured.err)
    assert status == 2
    assert "calib.npy" in line and words in line, line


def test_infer_records_its_outfit_and_eval_refuses_another(network, case, capsys):
    from lgnprep.cli.lgn import main as lgn
    from lgnprep.geometry.shapes import sphere
    from lgnprep.io.mesh import write_ply

    pred = case / "out" / "pred"
    pred.mkdir()
    write_ply(pred / "layer_00_body.ply", *sphere(0.12, 2))
    write_ply(pred / "layer_01_shirt.ply", *sphere(0.15, 2))
    (pred / "prediction.json").write_text(json.dumps({"outfit": "o0007_rest", "layers": ["body", "shirt"]}))
    assert lgn(["eval", str(pred), str(case / "in" / "outfits" / OUTFIT)]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "o0007_rest" in line and OUTFIT in line and "ground truth" in line
    (pred / "prediction.json").unlink()
    os.rename(pred / "layer_01_shirt.ply", pred / "layer_01_dress.ply")
    assert lgn(["eval", str(pred), str(case / "in" / "outfits" / OUTFIT)]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "dress" in line and "not in the ground-truth outfit" in line
    assert not (pred / "eval.json").exists()


# ----- one run per output folder -------------------------------------------------------------
def test_a_second_run_into_the_same_out_is_refused_naming_the_first(case, capsys):
    from lgnprep.run.lock import out_lock

    before = _tree(case / "out")
    with out_lock(case / "out", "lgnprep sample-fields (the test's)", name="fields"):
        assert main(_sample(case / "in")) == 2
        line = _one_error_line(capsys.readouterr().err)
        assert str(case / "out") in line and f"pid {os.getpid()}" in line and "the test's" in line
        # render-views into the same folder writes other files: its own lock, not this one
        with out_lock(case / "out", "lgnprep render-views (the test's)", name="views"):
            assert main(["render-views", str(case / "in" / "outfits"), "--out", str(case / "out")]) == 2
            assert "render-views (the test's)" in _one_error_line(capsys.readouterr().err)
    assert _tree(case / "out") == before


def test_the_lock_of_a_run_that_is_gone_is_taken_over(case, capsys):
    code = ("import os, sys\nfrom lgnprep.run.lock import out_lock\n"
            f"with out_lock({str(case / 'out')!r}, 'killed run', name='fields'):\n    os._exit(9)\n")
    assert subprocess.run([sys.executable, "-c", code], cwd=case).returncode == 9
    assert (case / "out" / ".lgnprep-fields.lock").exists()
    assert main(_sample(case / "in")) == 0
    assert "took over the lock of a run that is gone" in capsys.readouterr().out
    assert not (case / "out" / ".lgnprep-fields.lock").exists()
