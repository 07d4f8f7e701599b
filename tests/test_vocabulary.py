"""One vocabulary (lgnprep/categories.py): the rules, the library, the renderer, the network and
the export all agree with it."""

import numpy as np
import pytest

from lgnprep import categories as vocab


def test_the_tables_are_consistent():
    assert set(vocab.EXPECTED_LOOPS) == set(vocab.CATEGORIES)
    assert {c for c, _ in vocab.VARIANTS} == set(vocab.CATEGORIES)
    assert vocab.NET_SLOTS[0] == vocab.BODY and sorted(vocab.NET_SLOTS[1:]) == sorted(vocab.CATEGORIES)
    assert sorted(vocab.LGN_NAME_SLOTS) == sorted(vocab.CATEGORIES)
    assert sorted(vocab.LGN_BGR) == sorted(vocab.CATEGORIES)
    assert sorted(vocab.LABELS.values()) == list(range(vocab.N_LABELS))
    assert set(vocab.CATEGORIES) <= set(vocab.LABELS)
    assert sorted(vocab.LABEL_RGB) == list(range(vocab.N_LABELS))
    for category, bgr in vocab.LGN_BGR.items():
        assert vocab.LABEL_RGB[vocab.LABELS[category]] == bgr[::-1]
        assert np.allclose(np.array(vocab.preview_rgb(category)) * 255, bgr[::-1])
    assert len({tuple(rgb) for rgb in vocab.LABEL_RGB.values()}) == vocab.N_LABELS  # every label its colour


def test_the_library_accepts_exactly_the_variants():
    from lgnprep.garments.library import check_variant

    for category, variant in vocab.VARIANTS:
        sleeve = variant if category in vocab.SLEEVED else None
        length = variant if category == "pant" else None
        assert check_variant(category, sleeve, length) == (sleeve, length)


def test_the_shipped_rules_use_the_vocabulary():
    from lgnprep.outfits.rules import load_rules

    rules = load_rules()
    used = {c for combination in rules.combinations for c in combination.layers}
    assert used == set(vocab.CATEGORIES)


def test_the_renderer_labels_and_colours_are_the_vocabulary():
    from lgnprep.render import views
    from lgnprep.render.stage import label_image

    assert views.LABELS is vocab.LABELS and views.LABEL_RGB is vocab.LABEL_RGB
    labels = np.array([[vocab.LABELS[c] for c in vocab.CATEGORIES]], np.uint8)
    assert label_image(labels)[0].tolist() == [list(vocab.LGN_BGR[c][::-1]) for c in vocab.CATEGORIES]


def test_the_network_has_a_decoder_per_slot_and_tells_every_label_apart():
    pytest.importorskip("torch")
    from lgnprep.net import data, model

    assert model.SLOTS is vocab.NET_SLOTS and data.SLOTS is vocab.NET_SLOTS
    net = model.LayeredGarmentNet({"width": 8, "stacks": 1, "gif_stacks": 1, "hourglass_depth": 1, "feature_dim": 8,
                                   "norm_groups": 4, "decoder_hidden": [8], "generator_base": 4,
                                   "generator_down": 1, "generator_blocks": 1})
    assert len(net.sdf_decoders) == len(vocab.NET_SLOTS) and len(net.gif_decoders) == len(vocab.NET_SLOTS) - 1
    assert set(net.mask_generators) == set(net.indicator_generators) == set(vocab.CATEGORIES)
    colours = {tuple(data.PGN_COLOURS[label]) for label in vocab.LABELS.values()}
    assert len(colours) == vocab.N_LABELS  # the PGN image the generators read separates every label


def test_the_export_names_and_colours_follow_the_official_ones():
    from lgnprep.export import PGN_RGB
    from lgnprep.export.layout import stem

    parts = stem("knee-bent-v3", {"pant": "pant-long-00", "shirt": "s1"}).split("_")
    assert len(parts) == 1 + len(vocab.LGN_NAME_SLOTS)
    assert parts[1 + vocab.LGN_NAME_SLOTS.index("pant")] == "pant-long-00"
    assert parts[1 + vocab.LGN_NAME_SLOTS.index("shirt")] == "s1"
    assert parts[1 + vocab.LGN_NAME_SLOTS.index("coat")] == ""
    for category, bgr in vocab.LGN_BGR.items():
        assert tuple(PGN_RGB[vocab.LABELS[category]][::-1]) == bgr  # as cv2.imread returns them
    assert PGN_RGB[vocab.LABELS["skin"]].tolist() == PGN_RGB[vocab.LABELS["face"]].tolist() == [255, 255, 255]
