"""The four usage lines of the project, verbatim, in a dataset folder (subprocesses):

    lgnprep combine garments/ --poses 7
    lgnprep sample-fields
    lgnprep render-views
    lgn train shards/

The folder holds a small garment library and an ``lgnprep.yaml`` that keeps the run small."""

import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pyrender", reason="render-views needs pyrender")

LINES = ("lgnprep combine garments/ --poses 7", "lgnprep sample-fields", "lgnprep render-views", "lgn train shards/")
DATASET_CONFIG = """\
seed: 0
combine: {count: 1, rules: rules.yaml, preview: false}
sample_fields: {surface_count: 256, gif_count: 256, boundary_count: 32, remesh_resolution: 40, gif_resolution: 20}
render_views: {views: 2, size: 32}
data: {sdf_points: 128, gif_points: 64, surface_points: 64, batch_size: 1, workers: 0}
train:
  checkpoint_every: 5
  phases: [{name: masks, steps: 2}, {name: fields, steps: 3}, {name: cov, steps: 2}]
"""
RULES = "combinations:\n  - name: shirt\n    layers: [shirt]\n"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, anny_available):
    from lgnprep.garments.build import synth_library

    root = tmp_path_factory.mktemp("dataset")
    synth_library(root / "garments", seed=2, count=1, spacing=0.02, log=lambda m: None, cloth=False)
    (root / "lgnprep.yaml").write_text(DATASET_CONFIG)
    (root / "rules.yaml").write_text(RULES)
    scripts = Path(sys.executable).parent
    env = dict(os.environ, PATH=f"{scripts}{os.pathsep}{os.environ['PATH']}")
    outputs = {}
    for line in LINES:
        result = subprocess.run(shlex.split(line), cwd=root, capture_output=True, text=True, env=env)
        assert result.returncode == 0, (line, result.stdout[-2000:], result.stderr[-2000:])
        outputs[line] = result.stdout
    return root, outputs


def test_the_lines_leave_outfits_shards_and_a_run(dataset):
    root, _ = dataset
    outfits = sorted(p.parent.name for p in (root / "outfits").glob("*/outfit.json"))
    rejected = list((root / "outfits" / "rejected").glob("*.json"))
    assert len(outfits) + len(rejected) == 7 and outfits  # one combination in all 7 poses
    assert sorted(p.name for p in (root / "shards").glob("*.h5")) == ["fields-00000-of-00001.h5",
                                                                      "views-00000-of-00001.h5"]
    rows = (root / "runs" / "tiny" / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + 7  # header and the 7 steps of lgnprep.yaml


def test_each_line_says_what_it_read_wrote_and_which_config(dataset):
    root, outputs = dataset
    for line, printed in outputs.items():
        assert "read: " in printed and "wrote: " in printed and "resolved config: " in printed, line
    assert "config: lgnprep.yaml" in outputs[LINES[0]]
    assert "presets/tiny.yaml (preset 'tiny'" in outputs[LINES[3]] and "lgnprep.yaml" in outputs[LINES[3]]
    for resolved in ("outfits/combine_config.yaml", "shards/fields_config.json", "shards/views_config.json",
                     "runs/tiny/train_config.yaml"):
        assert (root / resolved).exists(), resolved


def test_a_rerun_resumes_everything(dataset):
    root, _ = dataset
    scripts = Path(sys.executable).parent
    env = dict(os.environ, PATH=f"{scripts}{os.pathsep}{os.environ['PATH']}")
    printed = subprocess.run(shlex.split(LINES[1]), cwd=root, capture_output=True, text=True, env=env).stdout
    assert "0 to write, 1 complete (skipped)" in printed
    printed = subprocess.run(shlex.split(LINES[0]), cwd=root, capture_output=True, text=True, env=env).stdout
    assert "7 outfits already finished" in printed
