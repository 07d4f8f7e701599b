"""One typed config: unknown keys and wrong types are refused in one line naming file, section
and key; flags, pipeline and lgn share the defaults."""

import subprocess
import sys
from pathlib import Path

import pytest

from lgnprep import config as cfg
from lgnprep.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def _one_line_error(command, cwd):
    result = subprocess.run([sys.executable, "-m", *command], capture_output=True, text=True, cwd=cwd)
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


def test_a_misspelt_key_in_the_dataset_config(tmp_path):
    (tmp_path / "lgnprep.yaml").write_text("sample_fields:\n  surface_cuont: 3\n")
    line = _one_line_error(["lgnprep", "sample-fields"], tmp_path)
    assert "lgnprep.yaml" in line and "'sample_fields'" in line and "surface_cuont" in line


def test_a_wrong_type_in_a_config_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  stacks: four\n")
    (tmp_path / "shards").mkdir()
    line = _one_line_error(["lgnprep.cli.lgn", "train", "shards", "--config", str(bad)], tmp_path)
    assert "bad.yaml" in line and "'model'" in line and "'stacks'" in line and "expected int" in line


def test_a_typo_in_the_network_section_is_not_ignored(tmp_path):
    path = tmp_path / "pipeline.yaml"
    path.write_text("model:\n  hourglass_dept: 2\n")
    with pytest.raises(ConfigError, match=r"pipeline\.yaml: section 'model': unknown keys hourglass_dept"):
        cfg.load_config(path)
    path.write_text("trian: {}\n")
    with pytest.raises(ConfigError, match=r"unknown sections trian"):
        cfg.load_config(path)
    path.write_text("train:\n  phases: [{name: masks, steps: ten}]\n")
    with pytest.raises(ConfigError, match=r"section 'train': key 'phases'\[0\]: key 'steps': expected int"):
        cfg.load_config(path)


def test_types_are_checked_and_coerced():
    section = cfg.CombineConfig.from_dict({"poses": ["rest", "walk"], "clearance": 0.004})
    assert section.poses == ["rest", "walk"] and cfg.CombineConfig.from_dict({"poses": 3}).poses == 3
    assert cfg.SampleFieldsConfig.from_dict({"sigma": 1}).sigma == 1.0  # an int is a float
    with pytest.raises(ConfigError, match="'count': expected int, got True"):
        cfg.CombineConfig.from_dict({"count": True})
    with pytest.raises(ConfigError, match="'clearance'"):
        cfg.CombineConfig.from_dict({"clearance": 0.5})
    with pytest.raises(ConfigError, match="'views': must be positive"):
        cfg.RenderViewsConfig.from_dict({"views": 0})


def test_shipped_configs_load_and_pipeline_defaults_are_the_clis():
    for path in (ROOT / "pipelines").glob("*.yaml"):
        cfg.load_config(path)
    for name in cfg.PRESETS:
        cfg.load_config(cfg.preset_path(name))
    paper = cfg.load_config(ROOT / "pipelines" / "paper.yaml")
    assert paper.model == cfg.ModelConfig() and paper.train == cfg.TrainConfig()  # the paper network
    defaults = cfg.Config()
    assert defaults.combine.poses == 7 and defaults.combine.count == 10  # as `lgnprep combine` without flags


def test_the_dataset_config_is_read_from_the_folder(tmp_path):
    assert cfg.dataset_config(folder=tmp_path).source == "defaults"
    (tmp_path / "lgnprep.yaml").write_text("seed: 4\ncombine: {count: 2}\n")
    found = cfg.dataset_config(folder=tmp_path)
    assert found.seed == 4 and found.combine.count == 2 and found.combine.poses == 7


def test_net_sections_of_the_dataset_config_override_the_preset(tmp_path):
    (tmp_path / "lgnprep.yaml").write_text("data: {batch_size: 1}\ntrain: {lr: 0.01}\n")
    tiny = cfg.load_config(cfg.preset_path("tiny"))
    merged = cfg.merged(tiny, cfg.dataset_config(folder=tmp_path), cfg.NET_SECTIONS)
    assert merged.data.batch_size == 1 and merged.train.lr == 0.01
    assert merged.model == tiny.model and merged.data.sdf_points == tiny.data.sdf_points


def test_poses_are_checked_once_and_named_where_they_came_from(tmp_path):
    """CombineConfig.check validates poses: a flag's message names the flag, a file's the file,
    the section and the key."""
    with pytest.raises(ConfigError, match=r"^--poses 9: the pose library has 7 poses \(rest, "):
        cfg.override(cfg.CombineConfig(), poses=9)
    with pytest.raises(ConfigError, match=r"^--poses rest,jump: unknown pose\(s\) jump; the pose library"):
        cfg.override(cfg.CombineConfig(), poses=["rest", "jump"])
    path = tmp_path / "run.yaml"
    path.write_text("combine:\n  poses: 12\n")
    with pytest.raises(ConfigError, match=r"run\.yaml: section 'combine': key 'poses': 12: the pose library has 7"):
        cfg.load_config(path)
    assert cfg.override(cfg.CombineConfig(), poses=["walk", "rest"]).poses == ["walk", "rest"]


def test_workers_default_to_the_machines_cores_and_the_choice_is_said(capsys):
    """Issue 41: with no --workers and no workers key, a stage uses this machine's cores, and says so once."""
    import argparse
    import os

    from lgnprep.cli.common import resolve
    from lgnprep.config import Config, machine_cores

    assert machine_cores() == len(os.sched_getaffinity(0))
    assert Config().workers == machine_cores()
    _, _, workers = resolve(argparse.Namespace(config=None, seed=None, workers=None))
    assert workers == machine_cores()
    said = capsys.readouterr().out
    assert said.count(f"workers: {workers}") == 1 and "--workers N" in said
    _, _, workers = resolve(argparse.Namespace(config=None, seed=None, workers=3))
    assert workers == 3 and "workers:" not in capsys.readouterr().out
