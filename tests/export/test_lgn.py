"""``lgnprep export --format lgn``: the official LGN loaders read the export unmodified."""

import json

import numpy as np
import pytest

from lgnprep.config import Config, RenderViewsConfig, SampleFieldsConfig
from lgnprep.errors import LgnprepError
from lgnprep.geometry.shapes import open_tube, sphere
from tests.export.contract import pgn_mask, silhouette_share, walk
from tests.reference import write_outfit

pytest.importorskip("pyrender", reason="the export renders its views")

SMALL = Config(sample_fields=SampleFieldsConfig(surface_count=512, gif_count=512, boundary_count=64,
                                                remesh_resolution=40, gif_resolution=24),
               render_views=RenderViewsConfig(views=2))
#: One outfit per official combo, and one (shirt tucked into a skirt) without a counterpart.
OUTFITS = {
    "o0000_rest": ("shirt", "pant"),
    "o0001_rest": ("pant", "shirt", "coat"),
    "o0002_rest": ("skirt", "shirt"),
    "o0003_rest": ("dress",),
    "o0004_rest": ("shirt", "pant", "coat"),
    "o0005_rest": ("shirt", "skirt"),
}


def _layers(garments, radius=0.16):
    """A sphere body in nested open tubes, each 2.5 cm wider and 10 cm shorter than the one inside
    (long enough for a GIF region on their axis)."""
    layers = [("body", *sphere(0.12, 3))]
    for k, category in enumerate(garments):
        v, f = open_tube(radius + 0.025 * k, 0.9 - 0.1 * k, 40, 14)
        layers.append((category, v + [0.0, -0.05 * k, 0.0], f))
    return layers


@pytest.fixture(scope="module")
def outfits(tmp_path_factory):
    root = tmp_path_factory.mktemp("outfits")
    for outfit_id, garments in OUTFITS.items():
        write_outfit(root, outfit_id, _layers(garments))
    return root


@pytest.fixture(scope="module")
def exported(outfits, tmp_path_factory):
    from lgnprep.export import export_lgn

    out = tmp_path_factory.mktemp("lgn")
    summary = export_lgn(outfits, out, SMALL, log=lambda m: None)
    return out, summary


def test_the_official_loader_reads_every_item(exported):
    out, summary = exported
    items = walk(out)
    assert len(items) == 5 * 2  # 5 outfits with a counterpart, 2 views each
    assert {item["combo"] for item in items} == {"shirt_pant_coat", "pant_shirt_coat", "skirt_shirt", "dress"}
    assert sorted(p.name for p in (out / "RENDERS").iterdir()) == ["dress", "pant_shirt_coat", "shirt_pant_coat",
                                                                   "skirt_shirt"]
    required = {"shirt_pant_coat": ("shirt", "pant"), "pant_shirt_coat": ("pant", "shirt"),
                "skirt_shirt": ("skirt", "shirt"), "dress": ("dress",)}
    for item in items:
        pose, *slots = item["stem"].split("_")
        ids = dict(zip(("pant", "shirt", "coat", "skirt", "dress"), slots))
        assert pose in ("rest-v0", "rest-v1")
        assert all(ids[c] for c in required[item["combo"]]) and "_" not in "".join(slots)
        for garment, data in item["labels"].items():
            assert np.abs(data["sdf"]).max() < 1  # the decoder's output 1 - 2 sigmoid lies in (-1, 1)
            if garment != "body":
                assert 0 < (data["ind_sdf"] < 0).mean() < 1
        if item["combo"] in ("shirt_pant_coat", "pant_shirt_coat"):
            assert item["masks"] and all(complete.any() and ind.any() for complete, ind in item["masks"].values())
    assert summary["combos"]["pant_shirt_coat"]["outfits"] == 1 and summary["coat_not_read"] == ["o0001_rest"]


def test_surface_samples_land_in_the_silhouette_and_the_outer_garment_shows(exported):
    out, _ = exported
    for item in walk(out):
        shares = silhouette_share(item)
        assert min(shares.values()) >= 0.99, (item["stem"], shares)
        coat = item["stem"].split("_")[3]
        outermost = "coat" if coat else list(item["labels"])[-1]
        assert pgn_mask(item["pgn"], outermost).any(), item["stem"]
        # their conventions: white background in the image, the body white in the pgn
        background = ~(item["pgn"] > 0).any(axis=-1)
        assert (item["image"][background] == 255).all()
        assert {tuple(c) for c in item["pgn"].reshape(-1, 3)} <= {(0, 0, 0), (255, 255, 255), (145, 65, 0),
                                                                  (65, 0, 65), (0, 145, 65), (145, 0, 65),
                                                                  (65, 65, 145)}


def test_an_outfit_without_counterpart_is_named(exported):
    out, summary = exported
    assert list(summary["unmapped"]) == ["o0005_rest"]
    assert "shirt < skirt" in summary["unmapped"]["o0005_rest"]
    saved = json.loads((out / "export_summary.json").read_text())
    assert saved["unmapped"] == summary["unmapped"]


def test_shared_files_are_written_once_and_the_export_is_deterministic(outfits, exported, tmp_path):
    from lgnprep.export import export_lgn

    out, _ = exported
    # o0000 and o0004 share the body and the innermost shirt (same geometry): one file each
    assert (out / "LABELS/posed_individual_garments/pose_rest-v0/shirt/shirt-1_data.pkl").exists()
    again = tmp_path / "again"
    export_lgn(outfits, again, SMALL, log=lambda m: None)
    files = sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    for path in files:
        assert (out / path).read_bytes() == (again / path).read_bytes(), path


def test_different_geometry_for_a_shared_file_is_an_error(outfits, tmp_path):
    from lgnprep.export import export_lgn

    root = tmp_path / "outfits"
    write_outfit(root, "o0000_rest", _layers(("shirt", "pant")))
    write_outfit(root, "o0001_rest", _layers(("shirt", "pant"), radius=0.2))  # another shirt_1, same name
    with pytest.raises(LgnprepError, match="outfits o0000_rest and o0001_rest give different geometry"):
        export_lgn(root, tmp_path / "lgn", SMALL, log=lambda m: None)
