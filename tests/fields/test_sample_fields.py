"""``lgnprep sample-fields`` on analytic outfits (a sphere body in open tubes): no anny needed."""

import json
import shutil

import h5py
import hdf5plugin
import numpy as np
import pytest

from lgnprep.conventions import GIF_DELTA, W_H
from lgnprep.io.shards import outfit_ids, read_outfit
from lgnprep.fields.stage import sample_fields
from lgnprep.run.stage import RunnerOptions
from lgnprep.geometry.gif import gif
from lgnprep.geometry.shapes import open_tube, sphere
from lgnprep.geometry.winding import winding_number
from tests.reference import write_outfit

SMALL = {"surface_count": 512, "gif_count": 512, "boundary_count": 64, "remesh_resolution": 48,
         "gif_resolution": 24}
BODY_RADIUS = 0.1


def _outfit(folder, outfit_id, shift):
    body = sphere(BODY_RADIUS, 3)
    inner = open_tube(0.15, 0.40, 48, 16)
    outer = open_tube(0.20, 0.30, 48, 12)
    write_outfit(folder, outfit_id, [(category, v + [shift, 0.0, 0.0], f) for category, (v, f)
                                     in (("body", body), ("shirt", inner), ("coat", outer))])


@pytest.fixture(scope="module")
def outfits(tmp_path_factory):
    root = tmp_path_factory.mktemp("outfits")
    for k in range(5):
        _outfit(root, f"o{k:04d}_rest", 0.01 * k)
    return root


@pytest.fixture(scope="module")
def serial(outfits, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    reports = sample_fields(outfits, out, seed=7, config=SMALL, runner=RunnerOptions(outfits_per_shard=2),
                            log=lambda m: None)
    return out, reports


def _arrays(folder):
    arrays = {}
    for path in sorted(folder.glob("fields-*.h5")):
        for outfit_id in outfit_ids(path):
            data = read_outfit(path, outfit_id)
            for key, value in data.items():
                arrays[path.name, outfit_id, key] = value
    return arrays


def _equal(a, b):
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key


def test_shards_have_the_configured_counts_and_schema(serial):
    out, reports = serial
    names = sorted(p.name for p in out.glob("fields-*.h5"))
    assert names == [f"fields-0000{k}-of-00003.h5" for k in range(3)]
    assert [r["outfits"] for r in reports] == [2, 2, 1] and not any(r["failed"] for r in reports)
    with h5py.File(out / names[0], "r") as handle:
        assert handle.attrs["schema_version"] == 4 and handle.attrs["units"] == "m"
        assert handle.attrs["sdf_sign"] == "negative inside" and handle.attrs["complete"]
        group = handle["outfits/o0000_rest"]
        assert group["sdf/points"].dtype == np.float32 and group["sdf/values"].shape[1] == 3
        assert group["gif/values"].dtype == np.uint8 and group["sdf/source_layer"].dtype == np.int8
        plist = group["sdf/points"].id.get_create_plist()
        filters = [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]
        assert filters == [h5py.h5z.FILTER_SHUFFLE, hdf5plugin.ZSTD_ID, h5py.h5z.FILTER_FLETCHER32]
    data = read_outfit(out / names[0], "o0000_rest")
    source = data["sdf/source_layer"]
    assert [(source == k).sum() for k in (-1, 0, 1, 2)] == [3 * 512 // 16, 512, 512, 512]
    assert np.bincount(data["surface/layer"]).tolist() == [512, 512, 512]
    gif_source = data["gif/source_layer"]
    assert (gif_source == -1).sum() == 2 * 512 // 16
    assert ((gif_source == 1).sum(), (gif_source == 2).sum()) == (512 + 64, 512 + 64)
    assert (data["gif/values"][:, 0] == 1).all()
    assert data["layer_categories"] == ["body", "shirt", "coat"]
    assert data["covers"] == [[1, 0], [2, 0], [2, 1]]
    # beside a cover: marked only at samples the covering check counts (within 1 mm of the inner
    # layer, in both GIFs, outside the cover within 5 cm), only there at the long shirt's ends out
    # of the short coat (|y| > 15 cm), never in the body's or the shirt's column (nothing is
    # beside the shirt); tests/fields/test_covering.py has the cases that mark some
    beside, values, gif = data["sdf/beside"], data["sdf/values"], data["sdf/gif"]
    assert beside.shape == values.shape and not beside[:, :2].any()
    counted = ((gif[:, 2] == 1) & (gif[:, 1] == 1) & (np.abs(values[:, 1]) < 1e-3) & (values[:, 2] < 0.05)
               & (values[:, 2] >= values[:, 1]))
    assert not (beside[:, 2] & ~counted).any()
    from scipy.spatial import cKDTree

    shirt_v, _ = open_tube(0.15, 0.40, 48, 16)
    _, nearest = cKDTree(shirt_v).query(data["sdf/points"][beside[:, 2] == 1])
    assert (np.abs(shirt_v[nearest, 1]) > 0.13).all()


def test_sdf_values_against_references(serial):
    out, _ = serial
    data = read_outfit(out / "fields-00000-of-00003.h5", "o0000_rest")
    points = data["sdf/points"].astype(np.float64)
    # the body is a sphere: closed form (the icosphere's chord error at subdivision 3 < 1 mm)
    analytic = np.linalg.norm(points, axis=1) - BODY_RADIUS
    assert np.abs(data["sdf/values"][:, 0] - analytic).max() < 1.5e-3
    # a garment: a fresh libigl evaluation on its own watertight remesh
    from lgnprep.geometry.garment import GarmentField
    from lgnprep.geometry.sdf import signed_distance

    v, f = open_tube(0.15, 0.40, 48, 16)
    remesh = GarmentField(v, f, resolution=48).watertight_mesh
    pick = np.random.default_rng(0).choice(len(points), 500, replace=False)
    direct = signed_distance(*remesh, points[pick])
    assert np.allclose(data["sdf/values"][pick, 1], direct, atol=1e-6)
    # unperturbed surface points lie on their layer's zero level set
    for layer in range(3):
        on = data["surface/points"][data["surface/layer"] == layer].astype(np.float64)
        if layer == 0:
            assert np.abs(np.linalg.norm(on, axis=1) - BODY_RADIUS).max() < 1.5e-3
        elif layer == 1:
            assert np.abs(signed_distance(*remesh, on)).max() < 1e-6
    normals = data["surface/normals"]
    assert np.allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-5)


def test_gif_values_follow_the_formula_on_exact_winding_numbers(serial):
    out, _ = serial
    data = read_outfit(out / "fields-00000-of-00003.h5", "o0000_rest")
    v, f = open_tube(0.15, 0.40, 48, 16)
    points = data["gif/points"].astype(np.float64)
    exact = gif(winding_number(v, f, points, exact=True), W_H, GIF_DELTA)
    mismatch = (exact != data["gif/values"][:, 1]).mean()
    assert mismatch == 0  # exact winding numbers decide near the thresholds
    assert 0.05 < data["gif/values"][:, 1].mean() < 0.95  # both sides of the level set sampled


def test_executors_agree(outfits, serial, tmp_path):
    out, _ = serial
    pool = tmp_path / "pool"
    sample_fields(outfits, pool, seed=7, config=SMALL, runner=RunnerOptions(outfits_per_shard=2, workers=2),
                  log=lambda m: None)
    _equal(_arrays(pool), _arrays(out))
    pytest.importorskip("dask.distributed")
    dask_out = tmp_path / "dask"
    sample_fields(outfits, dask_out, seed=7, config=SMALL,
                  runner=RunnerOptions(outfits_per_shard=2, workers=2, local_cluster=True), log=lambda m: None)
    _equal(_arrays(dask_out), _arrays(out))


def test_failure_then_resume_gives_the_uninterrupted_shards(outfits, serial, tmp_path):
    out, _ = serial
    broken = tmp_path / "outfits"
    shutil.copytree(outfits, broken)
    meta_path = broken / "o0002_rest" / "outfit.json"
    good = meta_path.read_text()
    meta_path.write_text("{not json")  # the third outfit fails
    shards = tmp_path / "shards"
    lines = []
    reports = sample_fields(broken, shards, seed=7, config=SMALL, runner=RunnerOptions(outfits_per_shard=2),
                            log=lines.append)
    assert {k for r in reports for k in r["failed"]} == {"o0002_rest"}
    assert any("outfit o0002_rest failed" in line and "outfit.json" in line for line in lines)
    assert outfit_ids(shards / "fields-00001-of-00003.h5") == ["o0003_rest"]
    from lgnprep.cli.common import shards_written

    assert shards_written(reports) == "2 shards written this run, 1 incomplete (1 outfit failed: a rerun redoes them)"
    meta_path.write_text(good)
    before = {p.name: p.stat().st_mtime_ns for p in shards.glob("fields-*.h5")}
    lines = []
    sample_fields(broken, shards, seed=7, config=SMALL, runner=RunnerOptions(outfits_per_shard=2), log=lines.append)
    assert "1 to write, 2 complete (skipped)" in lines[0]
    after = {p.name: p.stat().st_mtime_ns for p in shards.glob("fields-*.h5")}
    assert after["fields-00000-of-00003.h5"] == before["fields-00000-of-00003.h5"]
    _equal(_arrays(shards), _arrays(out))
    # a truncated shard is detected and redone
    path = shards / "fields-00002-of-00003.h5"
    path.write_bytes(path.read_bytes()[:1000])
    lines = []
    sample_fields(broken, shards, seed=7, config=SMALL, runner=RunnerOptions(outfits_per_shard=2), log=lines.append)
    assert "1 to write, 2 complete (skipped)" in lines[0]
    _equal(_arrays(shards), _arrays(out))


def test_inspect_reports_the_covering_relationship(serial, tmp_path):
    from lgnprep.fields.inspect import inspect

    out, _ = serial
    lines = []
    summaries, failures = inspect(out / "fields-00000-of-00003.h5", tmp_path / "slice.png", log=lines.append)
    assert failures == []
    assert (tmp_path / "slice.png").stat().st_size > 2000
    rows = summaries[0]["checks"]
    assert [r["pair"] for r in rows] == [[1, 0], [2, 0], [2, 1]]
    assert sum(r["near"] for r in rows) > 0 and rows[1]["overlap"] > 0
    assert any("covers" in line and "near the inner surface" in line for line in lines)


def test_inspect_names_an_outfit_that_breaks_the_relationship(tmp_path):
    """Swap the layers (the inner tube listed as covering the outer one): the check fails."""
    from lgnprep.fields.inspect import inspect

    root = tmp_path / "outfits"
    _outfit(root, "o0000_rest", 0.0)
    meta_path = root / "o0000_rest" / "outfit.json"
    meta = json.loads(meta_path.read_text())
    meta["layers"][1], meta["layers"][2] = meta["layers"][2], meta["layers"][1]
    meta_path.write_text(json.dumps(meta))
    sample_fields(root, tmp_path / "shards", seed=1, config=SMALL, log=lambda m: None)
    _, failures = inspect(tmp_path / "shards" / "fields-00000-of-00001.h5", tmp_path / "x.png", log=lambda m: None)
    assert failures and failures[0].startswith("o0000_rest: layers 2 over 1")


def test_bad_input_names_the_file(tmp_path):
    from lgnprep.errors import LgnprepError

    with pytest.raises(LgnprepError, match="no outfits"):
        sample_fields(tmp_path, tmp_path / "s", log=lambda m: None)
    with pytest.raises(LgnprepError, match="unknown keys surface_cuont"):
        sample_fields(tmp_path, tmp_path / "s", config={"surface_cuont": 3}, log=lambda m: None)
