"""Shards detect corruption: a damaged shard is redone by the next run and named by inspect."""

import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from lgnprep.cli import main
from lgnprep.fields.stage import sample_fields
from lgnprep.run.stage import RunnerOptions
from lgnprep.geometry.shapes import open_tube, sphere
from lgnprep.io.shards import check_shard, outfit_ids, read_outfit
from tests.reference import write_outfit

SMALL = {"surface_count": 4096, "gif_count": 2048, "boundary_count": 256, "remesh_resolution": 40,
         "gif_resolution": 20}


@pytest.fixture(scope="module")
def outfits(tmp_path_factory):
    root = tmp_path_factory.mktemp("outfits")
    for k in range(3):
        write_outfit(root, f"o{k:04d}_rest", [("body", *sphere(0.1, 3)),
                                              ("shirt", *(lambda v, f: (v + [0.01 * k, 0, 0], f))(*open_tube(0.15, 0.4, 32, 10)))])
    return root


@pytest.fixture(scope="module")
def untouched(outfits, tmp_path_factory):
    out = tmp_path_factory.mktemp("untouched")
    sample_fields(outfits, out, seed=3, config=SMALL, runner=RunnerOptions(outfits_per_shard=1), log=lambda m: None)
    return out


def _arrays(folder):
    return {(p.name, o, k): v for p in sorted(folder.glob("fields-*.h5")) for o in outfit_ids(p)
            for k, v in read_outfit(p, o).items()}


def test_every_dataset_carries_a_checksum(untouched):
    with h5py.File(untouched / "fields-00000-of-00003.h5", "r") as handle:
        datasets = []
        handle.visititems(lambda name, item: datasets.append(item) if isinstance(item, h5py.Dataset) else None)
        assert len(datasets) == 11
        assert all(d.fletcher32 for d in datasets if d.size)
    assert check_shard(untouched / "fields-00000-of-00003.h5") == 11


def test_a_damaged_shard_is_redone_and_named(outfits, untouched, tmp_path, capsys):
    shards = tmp_path / "shards"
    shutil.copytree(untouched, shards)
    damaged = shards / "fields-00001-of-00003.h5"
    data = bytearray(damaged.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = bytes((b + 1) % 256 for b in data[middle:middle + 64])
    damaged.write_bytes(bytes(data))

    # inspect: exit 2, one line naming the file and the dataset
    assert main(["inspect", str(damaged)]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1
    assert str(damaged) in error and "dataset /outfits/o0001_rest/" in error and "damaged" in error

    before = {p.name: p.stat().st_mtime_ns for p in shards.glob("fields-*.h5")}
    lines = []
    sample_fields(outfits, shards, seed=3, config=SMALL, runner=RunnerOptions(outfits_per_shard=1), log=lines.append)
    assert "1 to write, 2 complete (skipped)" in lines[0]
    after = {p.name: p.stat().st_mtime_ns for p in shards.glob("fields-*.h5")}
    assert [name for name in before if before[name] != after[name]] == [damaged.name]
    a, b = _arrays(shards), _arrays(untouched)
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key


def test_manifest_verify_names_the_damaged_dataset(untouched, tmp_path):
    from lgnprep.io import manifest

    shards = tmp_path / "shards"
    shutil.copytree(untouched, shards)
    path = shards / "fields-00002-of-00003.h5"
    manifest.record(tmp_path / "data_manifest.yaml", "sample-fields", [path])
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = bytes(64)
    path.write_bytes(bytes(data))
    result = subprocess.run([sys.executable, "-m", "lgnprep", "manifest", "verify", str(tmp_path / "data_manifest.yaml")],
                            capture_output=True, text=True)
    assert result.returncode == 1
    (problem,) = [line for line in result.stdout.splitlines() if "changed" in line]
    assert "dataset /outfits/o0002_rest/" in problem and "damaged" in problem
