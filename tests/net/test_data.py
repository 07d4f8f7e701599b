"""The training loader: each item's samples are one contiguous run of the shard's shuffled rows,
and ``prepare`` makes the network's floats from the stored pixels exactly as the stored arrays
say (read back here through the shard readers, not the loader)."""

import numpy as np
import pytest

pytest.importorskip("pyrender", reason="the views need pyrender")

from tests.reference import sleeve_shards  # noqa: E402


@pytest.fixture(scope="module")
def shards(tmp_path_factory):
    return sleeve_shards(tmp_path_factory.mktemp("data"), {
        "surface_count": 1024, "gif_count": 1024, "boundary_count": 128, "remesh_resolution": 48,
        "gif_resolution": 24}, {"views": 2, "size": 48})


def _stored(shards):
    from lgnprep.fields.sample import DATASETS
    from lgnprep.io.shards import read_outfit
    from lgnprep.render.stage import read_views

    fields = read_outfit(sorted(shards.glob("fields-*.h5"))[0], "o0000_rest", DATASETS)
    views = read_views(sorted(shards.glob("views-*.h5"))[0], "o0000_rest")
    return fields, views


def _run_start(rows, item):
    """Where ``item`` (rows drawn by the loader) starts as a contiguous run inside ``rows``."""
    starts = np.flatnonzero((rows == item[0]).all(axis=1))
    for start in starts:
        if np.array_equal(rows[start:start + len(item)], item):
            return int(start)
    return None


def test_rows_are_shuffled_once_for_every_dataset_of_a_group(shards):
    fields, _ = _stored(shards)
    source = fields["sdf/source_layer"]
    assert np.any(np.diff(source) < 0)  # no longer grouped by layer
    assert np.bincount(source + 1).tolist()[1:] == [1024, 1024, 1024]  # the same samples
    # the same permutation for points and values: surface points lie on their own layer's zero set
    body = fields["surface/layer"] == 0
    assert np.abs(np.linalg.norm(fields["surface/points"][body], axis=1) - 0.12).max() < 2e-3


def test_items_are_contiguous_runs_with_their_values_by_slot(shards):
    from lgnprep.categories import NET_SLOTS
    from lgnprep.net.data import LayeredDataset

    fields, _ = _stored(shards)
    dataset = LayeredDataset(shards, sdf_points=500, gif_points=300, surface_points=200, seed=3)
    item = dataset[0]
    slots = [NET_SLOTS.index(c) for c in ("body", "shirt", "coat")]
    start = _run_start(fields["sdf/points"], item["sdf_points"].numpy())
    assert start is not None
    rows = slice(start, start + 500)
    assert np.array_equal(item["sdf_values"].numpy()[:, slots], fields["sdf/values"][rows])
    assert np.array_equal(item["sdf_gif"].numpy()[:, slots], fields["sdf/gif"][rows])
    others = [k for k in range(len(NET_SLOTS)) if k not in slots]
    assert not item["sdf_values"].numpy()[:, others].any()
    gif_start = _run_start(fields["gif/points"], item["gif_points"].numpy())
    assert np.array_equal(item["gif_values"].numpy()[:, slots], fields["gif/values"][gif_start:gif_start + 300])
    surface_start = _run_start(fields["surface/points"], item["surface_points"].numpy())
    assert np.array_equal(item["surface_normals"].numpy(),
                          fields["surface/normals"][surface_start:surface_start + 200])
    # seeded: the same item again, another window in another epoch
    assert np.array_equal(dataset[0]["sdf_points"].numpy(), item["sdf_points"].numpy())
    dataset.epoch = 1
    assert _run_start(fields["sdf/points"], dataset[0]["sdf_points"].numpy()) != start


def test_prepare_gives_the_network_floats_of_the_stored_pixels(shards):
    from lgnprep.categories import LABEL_RGB, NET_SLOTS
    from lgnprep.net.data import LayeredDataset, collate, prepare

    _, views = _stored(shards)
    dataset = LayeredDataset(shards, sdf_points=64, gif_points=64, surface_points=64)
    view = dataset.items[1][1]
    batch = prepare(collate([dataset[1]]))
    silhouette = views["segmentation"][view] != 0  # what inference takes for the body's mask
    rgb = views["rgb"][view].astype(np.float64)
    assert np.allclose(batch["image"][0].numpy().transpose(1, 2, 0), rgb / 127.5 - 1, atol=1e-6)
    front = views["normal_front"][view].astype(np.float64) / 127.5 - 1
    expected = np.where(silhouette[..., None], front, 0.0)
    assert np.allclose(batch["normal_front"][0].numpy().transpose(1, 2, 0), expected, atol=1e-6)
    segmentation = views["segmentation"][view]
    pgn = batch["pgn"][0].numpy().transpose(1, 2, 0)
    for label in np.unique(segmentation):
        colour = np.asarray(LABEL_RGB.get(int(label), (0, 0, 0))) / 127.5 - 1
        assert np.allclose(pgn[segmentation == label], colour, atol=1e-6)
    shirt = NET_SLOTS.index("shirt")
    assert batch["complete"].dtype.is_floating_point
    assert np.array_equal(batch["complete"][0, shirt].numpy(), views["mask_complete"][view, 1].astype(np.float32))
    assert np.array_equal(batch["visible"][0, 0].numpy(), silhouette.astype(np.float32))
    assert np.array_equal(batch["complete"][0, 0].numpy(), silhouette.astype(np.float32))


def test_training_and_inference_take_the_same_body_mask(shards):
    """Pixel for pixel on every view: the loader's body mask, the masked inputs there, and the
    silhouette inference builds from the segmentation (issue 29: the union of the complete masks
    added a rim of edge pixels where normals decode to (-1, -1, -1))."""
    import torch

    from lgnprep.net.data import LayeredDataset, collate, prepare

    _, views = _stored(shards)
    dataset = LayeredDataset(shards, sdf_points=64, gif_points=64, surface_points=64)
    for index, (_, view) in enumerate(dataset.items):
        batch = prepare(collate([dataset[index]]))
        inference = torch.as_tensor(views["segmentation"][view] != 0, dtype=torch.float32)
        assert torch.equal(batch["complete"][0, 0], inference)
        rim = views["mask_complete"][view].any(axis=0) & ~(views["segmentation"][view] != 0)
        assert rim.any()  # the edge pixels exist, and are background for both
        assert (batch["normal_front"][0][:, torch.from_numpy(rim)] == 0).all()


def test_a_field_shard_of_the_old_schema_is_refused_and_rewritten(shards, tmp_path):
    """Schema 1 stored rows in sampling order: windows of it would be biased subsets, so the
    loader refuses it by name, and the stage no longer counts it complete (it is written again)."""
    import shutil

    import h5py

    from lgnprep.errors import ShardError
    from lgnprep.fields.sample import DATASETS
    from lgnprep.io.shards import index_shards, shard_is_complete

    old = tmp_path / "shards"
    shutil.copytree(shards, old)
    path = sorted(old.glob("fields-*.h5"))[0]
    with h5py.File(path, "r") as handle:
        config_hash = handle.attrs["config_hash"]
    assert shard_is_complete(path, ["o0000_rest"], config_hash, DATASETS)
    with h5py.File(path, "a") as handle:
        handle.attrs["schema_version"] = 1
    with pytest.raises(ShardError, match=rf"{path.name}: field shard of schema 1.*sample-fields again"):
        index_shards(old)
    assert not shard_is_complete(path, ["o0000_rest"], config_hash, DATASETS)


def test_the_paper_preset_trains_on_near_front_views(shards):
    """Views 0 and 180 deg in the test shards: the paper preset's band (45 deg about the front,
    the authors' camera) keeps the front one; the tiny preset keeps both."""
    from lgnprep.config import load_config, preset_path
    from lgnprep.net.data import LayeredDataset, near_front_views
    from lgnprep.io.shards import index_shards

    paper, tiny = (load_config(preset_path(name)).data for name in ("paper", "tiny"))
    assert paper.azimuth_band == 45 and tiny.azimuth_band == 180
    _, views = _stored(shards)
    assert views["azimuth_deg"].tolist() == [0.0, 180.0]
    near = LayeredDataset(shards, 64, 64, 64, azimuth_band=paper.azimuth_band)
    every = LayeredDataset(shards, 64, 64, 64, azimuth_band=tiny.azimuth_band)
    assert sorted({v for _, v in near.items}) == [0] and sorted({v for _, v in every.items}) == [0, 1]
    index = index_shards(shards)
    assert near_front_views(index, 179.0)["o0000_rest"] == [0]
    assert near_front_views(index, 180.0)["o0000_rest"] == [0, 1]
    from lgnprep.net.data import off_front

    assert off_front(np.arange(0, 360, 45)).tolist() == [0, 45, 90, 135, 180, 135, 90, 45]
