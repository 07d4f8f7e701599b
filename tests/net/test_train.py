"""Overfitting one analytic outfit with a tiny config on the CPU; resume; inference; eval."""

import csv
import json

import numpy as np
import pytest
import yaml

pytest.importorskip("pyrender", reason="the views need pyrender")

from tests.reference import sleeve_shards  # noqa: E402

STEPS = {"masks": 200, "fields": 200, "cov": 20}


@pytest.fixture(scope="module")
def shards(tmp_path_factory):
    root = tmp_path_factory.mktemp("net")
    sleeve_shards(root, {"surface_count": 2048, "gif_count": 2048, "boundary_count": 256, "remesh_resolution": 64,
                         "gif_resolution": 32}, {"views": 2, "size": 64})
    return root


@pytest.fixture(scope="module")
def trained(shards):
    from lgnprep.net.train import train

    config = yaml.safe_load(open("pipelines/tiny.yaml"))
    config["train"]["phases"] = [{"name": k, "steps": v} for k, v in STEPS.items()]
    config["train"]["checkpoint_every"] = 40
    config["data"].update(sdf_points=512, gif_points=256, surface_points=256)
    path = shards / "tiny_test.yaml"
    path.write_text(yaml.safe_dump(config))
    run = shards / "run"
    train(shards / "shards", path, run, max_steps=220, log=lambda m: None)  # interrupted...
    lines = []
    train(shards / "shards", path, run, log=lines.append)  # ...and resumed
    return run, lines


def test_training_resumes_and_writes_metrics(trained):
    run, lines = trained
    assert lines[0].startswith("resumed from") and "step 220" in lines[0]
    rows = list(csv.DictReader(open(run / "metrics.csv")))
    assert [int(r["step"]) for r in rows] == list(range(1, sum(STEPS.values()) + 1))
    assert [r["phase"] for r in rows] == [k for k, v in STEPS.items() for _ in range(v)]
    assert {"loss", "l_sdf", "l_gif", "l_igr", "l_cov", "l_mask", "l_normal"} <= set(rows[0])
    assert float(rows[-1]["l_cov"]) >= 0 and float(rows[0]["l_cov"]) == 0
    assert (run / "loss.png").stat().st_size > 5000
    assert (run / "checkpoints" / "last.pt").exists()


def test_overfitting_drops_the_sdf_error(trained):
    run, _ = trained
    rows = [r for r in csv.DictReader(open(run / "metrics.csv")) if r["phase"] != "masks"]
    first = np.mean([float(r["l_sdf"]) for r in rows[:5]])
    last = np.mean([float(r["l_sdf"]) for r in rows[-10:]])
    assert last < first / 4, (first, last)


def test_inference_on_its_own_view_gives_separated_layers(trained, shards, tmp_path):
    from lgnprep.io.shards import read_outfit
    from lgnprep.net.evaluate import evaluate
    from lgnprep.net.infer import infer, load_model, write_meshes
    from lgnprep.geometry.contact import Surface, penetration
    from lgnprep.render.views import DATASETS

    run, _ = trained
    model, _ = load_model(run / "checkpoints" / "last.pt")
    data = read_outfit(shards / "shards" / "views-00000-of-00001.h5", "o0000_rest", DATASETS, "views/")
    categories = ["body", "shirt", "coat"]
    covers = [(1, 0), (2, 0), (2, 1)]
    meshes, s = infer(model, data["rgb"][0], data["segmentation"][0], data["calib"][0].astype(np.float64),
                      categories, covers, resolution=48)
    assert all(len(meshes[k][1]) > 100 for k in range(3))
    for j, i in covers:
        report = penetration(Surface(*meshes[j], closed=False), Surface(*meshes[i], closed=(i == 0)))
        assert report.penetration_m < 1e-4, (j, i, report)
    write_meshes(tmp_path, meshes, categories)
    result = evaluate(tmp_path, shards / "outfits" / "o0000_rest", samples=2000)
    assert [r["layer"] for r in result["layers"]] == categories
    assert all(np.isfinite(r["chamfer_cm"]) for r in result["layers"])


def test_cli_infer_and_eval(trained, shards, tmp_path, capsys):
    from lgnprep.cli.lgn import main

    run, _ = trained
    view = f"{shards / 'shards' / 'views-00000-of-00001.h5'}:o0000_rest:1"
    assert main(["infer", "--view", view, "--layers", "shirt,coat", "--covers", "coat>shirt",
                 "--checkpoint", str(run / "checkpoints" / "last.pt"), "--out", str(tmp_path / "pred"),
                 "--resolution", "32"]) == 0
    assert sorted(p.name for p in (tmp_path / "pred").glob("*.ply"))[-1] == "layer_02_coat.ply"
    assert main(["eval", str(tmp_path / "pred"), str(shards / "outfits" / "o0000_rest")]) == 0
    printed = capsys.readouterr().out
    assert "Chamfer cm" in printed and "max penetration coat over shirt" in printed
    # several prediction folders (runs of other seeds; here another resolution): mean and spread
    assert main(["infer", "--view", view, "--layers", "shirt,coat", "--covers", "coat>shirt",
                 "--checkpoint", str(run / "checkpoints" / "last.pt"), "--out", str(tmp_path / "pred2"),
                 "--resolution", "24"]) == 0
    assert main(["eval", str(tmp_path / "pred"), str(tmp_path / "pred2"), str(shards / "outfits" / "o0000_rest"),
                 "--json", str(tmp_path / "pooled.json")]) == 0
    assert "mean over 2 training seeds" in capsys.readouterr().out
    pooled = json.loads((tmp_path / "pooled.json").read_text())
    one = json.loads((tmp_path / "pred" / "eval.json").read_text())
    for layer, alone in zip(pooled["layers"], one["layers"]):
        assert layer["chamfer_cm_per_seed"][0] == alone["chamfer_cm"] and layer["chamfer_cm_spread"] >= 0
    assert main(["infer", "--layers", "shirt", "--checkpoint", str(tmp_path / "none.pt"),
                 "--out", str(tmp_path / "x")]) == 2


class Payload:
    """Not a tensor, not plain data: a checkpoint holding it must not be unpickled."""

    def __reduce__(self):
        return (print, ("this ran while loading a checkpoint",))


def test_a_checkpoint_carrying_code_is_refused(trained, tmp_path, capsys):
    import torch

    from lgnprep.cli.lgn import main

    run, _ = trained
    state = torch.load(run / "checkpoints" / "last.pt", weights_only=True)  # ours loads safely
    state["payload"] = Payload()
    evil = tmp_path / "evil.pt"
    torch.save(state, evil)
    capsys.readouterr()
    assert main(["infer", "--view", "x:y:0", "--layers", "shirt", "--checkpoint", str(evil),
                 "--out", str(tmp_path / "p")]) == 2
    captured = capsys.readouterr()
    assert "this ran" not in captured.out
    error = captured.err.strip()
    assert len(error.splitlines()) == 1 and "evil.pt: refused" in error


def test_resume_reproduces_the_uninterrupted_run(shards, tmp_path):
    import torch

    from lgnprep.net.train import train

    config = yaml.safe_load(open("pipelines/tiny.yaml"))
    config["train"].update(checkpoint_every=4, phases=[{"name": "masks", "steps": 5}, {"name": "fields", "steps": 6},
                                                       {"name": "cov", "steps": 3}])
    config["data"].update(sdf_points=256, gif_points=128, surface_points=128, batch_size=1)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(config))
    train(shards / "shards", path, tmp_path / "straight", log=lambda m: None)
    train(shards / "shards", path, tmp_path / "resumed", max_steps=7, log=lambda m: None)  # stops mid-epoch
    train(shards / "shards", path, tmp_path / "resumed", log=lambda m: None)
    a = torch.load(tmp_path / "straight" / "checkpoints" / "last.pt", weights_only=True)
    b = torch.load(tmp_path / "resumed" / "checkpoints" / "last.pt", weights_only=True)
    assert a["step"] == b["step"] == 14
    for key, value in a["model"].items():
        assert torch.equal(value, b["model"][key]), key
    losses = [[r["loss"] for r in csv.DictReader(open(tmp_path / run / "metrics.csv"))] for run in ("straight", "resumed")]
    assert losses[0] == losses[1]


def test_pretrained_normal_networks_stay_frozen_while_the_rest_trains(shards, tmp_path):
    """``train.normal_weights`` (``lgn train --normal-weights``): the normal networks start
    from the file and do not move; the mask generators do; ``l_normal`` is 0."""
    import torch

    from lgnprep.config import load_config
    from lgnprep.net.model import LayeredGarmentNet
    from lgnprep.net.train import train
    from tests.net.test_model import _pifuhd_checkpoint

    config = yaml.safe_load(open("pipelines/tiny.yaml"))
    config["train"].update(checkpoint_every=3, phases=[{"name": "masks", "steps": 3}])
    config["data"].update(sdf_points=128, gif_points=64, surface_points=64, batch_size=1)
    torch.manual_seed(5)
    donor = LayeredGarmentNet(load_config(_write(tmp_path / "c0.yaml", config)).model)
    _pifuhd_checkpoint(tmp_path / "pifuhd.pt", donor)
    config["train"]["normal_weights"] = str(tmp_path / "pifuhd.pt")
    train(shards / "shards", _write(tmp_path / "c.yaml", config), tmp_path / "run", log=lambda m: None)
    state = torch.load(tmp_path / "run" / "checkpoints" / "last.pt", weights_only=True)["model"]
    for key, value in donor.state_dict().items():
        if key.startswith(("normal_front.", "normal_back.")):
            assert torch.equal(state[key], value), key
    torch.manual_seed(config["train"]["seed"])  # the run's own initial weights
    start = LayeredGarmentNet(load_config(tmp_path / "c.yaml").model).state_dict()
    assert not torch.equal(start["normal_front.net.1.weight"], donor.state_dict()["normal_front.net.1.weight"])
    moved = [not torch.equal(state[k], start[k]) for k in state if k.startswith("mask_generators.shirt.")]
    assert any(moved)
    rows = list(csv.DictReader(open(tmp_path / "run" / "metrics.csv")))
    assert rows and all(float(r["l_normal"]) == 0 for r in rows)


def _write(path, config):
    path.write_text(yaml.safe_dump(config))
    return path


def test_the_authors_optimiser_steps_each_layer_with_its_own_adam(shards, tmp_path):
    """``train.optimiser: authors``: per item and layer an L1 and an IGR step with that layer's
    Adam (holding the shared encoder) and a GIF step for a garment; the other layers' decoders do
    not move. Checked on one field step of one item (the body, a shirt and a coat)."""
    import torch

    from lgnprep.config import load_config
    from lgnprep.net.train import Run

    config = yaml.safe_load(open("pipelines/tiny.yaml"))
    config["train"].update(optimiser="authors", phases=[{"name": "fields", "steps": 1}])
    config["data"].update(sdf_points=128, gif_points=64, surface_points=64, batch_size=1)
    run = Run(shards / "shards", load_config(_write(tmp_path / "c.yaml", config)), tmp_path / "run")
    before = {k: v.clone() for k, v in run.model.state_dict().items()}
    batch = next(run.batches())
    present = torch.nonzero(batch["present"][0] > 0).flatten().tolist()
    assert present == [0, 1, 3]  # the body, the shirt and the coat slots
    run.train_step(batch, "fields")
    after = run.model.state_dict()

    def steps(optimiser, parameter):
        return int(optimiser.state[parameter]["step"]) if parameter in optimiser.state else 0

    encoder = next(run.model.sdf_encoder.parameters())
    for slot in present:
        decoder = next(run.model.sdf_decoders[slot].parameters())
        assert steps(run.layer_optimisers[slot], decoder) == 2 and steps(run.layer_optimisers[slot], encoder) == 2
    for slot in present[1:]:
        assert steps(run.gif_optimisers[slot - 1], next(run.model.gif_decoders[slot - 1].parameters())) == 1
    for slot in set(range(len(run.model.sdf_decoders))) - set(present):
        for key in before:
            if key.startswith(f"sdf_decoders.{slot}."):
                assert torch.equal(before[key], after[key]), key
    assert not torch.equal(before["sdf_decoders.1.layers.0.weight"], after["sdf_decoders.1.layers.0.weight"])
    assert not run.optimiser.state  # the joint Adam is the masks phase's only


def test_the_authors_optimiser_resumes_exactly(shards, tmp_path):
    """Its per-layer optimisers go into the checkpoint: a resumed run equals the straight one."""
    import torch

    from lgnprep.net.train import train

    config = yaml.safe_load(open("pipelines/tiny.yaml"))
    config["train"].update(optimiser="authors", checkpoint_every=3,
                           phases=[{"name": "masks", "steps": 2}, {"name": "fields", "steps": 3},
                                   {"name": "cov", "steps": 2}])
    config["data"].update(sdf_points=128, gif_points=64, surface_points=64, batch_size=1)
    path = _write(tmp_path / "c.yaml", config)
    train(shards / "shards", path, tmp_path / "straight", log=lambda m: None)
    train(shards / "shards", path, tmp_path / "resumed", max_steps=4, log=lambda m: None)
    train(shards / "shards", path, tmp_path / "resumed", log=lambda m: None)
    a = torch.load(tmp_path / "straight" / "checkpoints" / "last.pt", weights_only=True)
    b = torch.load(tmp_path / "resumed" / "checkpoints" / "last.pt", weights_only=True)
    assert a["step"] == b["step"] == 7 and len(a["authors_optimizers"]) > 0
    for key, value in a["model"].items():
        assert torch.equal(value, b["model"][key]), key


def test_frozen_inputs_are_the_generators_outputs_item_by_item(shards, tmp_path):
    """The field phases' masks and normals, kept per item (``train.frozen_inputs_mb``): what
    :func:`predicted_inputs` gives the batch, each item computed alone; kept until a masks step
    trains the generators again; nothing kept at a limit of 0."""
    import torch

    from lgnprep.config import load_config
    from lgnprep.net.train import FrozenInputs, Run, predicted_inputs

    config = yaml.safe_load(open("pipelines/tiny.yaml"))
    config["data"].update(sdf_points=64, gif_points=64, surface_points=64, batch_size=2)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(config))
    run = Run(shards / "shards", load_config(path), tmp_path / "run")
    batch = next(run.batches())
    assert len(batch["id"]) == 2
    want = predicted_inputs(run.model, batch)
    got = run.frozen_inputs(run.model, batch)
    assert torch.equal(got[0], want[0]) and got[1] == want[1]
    for a, b in zip(got[2:], want[2:]):
        assert a.shape == b.shape
        assert (a - b).abs().max() < 1e-5  # alone against in a batch of two: rounding only
    assert set(run.frozen_inputs.kept) == set(batch["id"])
    with torch.no_grad():
        for p in run.model.normal_front.parameters():
            p.add_(0.05)
    assert torch.equal(run.frozen_inputs(run.model, batch)[4], got[4])  # kept: the generators are frozen
    run.train_step(batch, "masks")
    assert not run.frozen_inputs.kept  # a masks step trains them: forgotten
    assert not torch.equal(run.frozen_inputs(run.model, batch)[4], got[4])
    nothing = FrozenInputs(0)
    assert torch.equal(nothing(run.model, batch)[4], run.frozen_inputs(run.model, batch)[4])
    assert not nothing.kept
