"""The checks of a layered drape's result (lgnprep.outfits.layered.check_layers) fail for cloth
that left the body."""

import numpy as np
import pytest

pytest.importorskip("newton", reason="the cloth tests need newton (pip install -e '.[test]')")

from tests.garments.test_motion import _sheet, _slab  # noqa: E402


def _check(offset):
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.engine import Cloth, Scene
    from lgnprep.outfits.layered import check_layers

    body, faces = _slab(0.0)
    vertices, cloth_faces, pattern = _sheet(height=0.006, cells=6)
    scene = Scene((Cloth(vertices, cloth_faces, pattern, np.zeros(0, np.int64)),), body, faces)
    return check_layers(scene, [vertices + [0.0, offset, 0.0]], DrapeSettings(), ["layer 1 (sheet)"])


def test_a_layer_that_fell_off_the_body_is_named():
    _, reports, problems = _check(-5.0)
    assert reports[0]["median_distance_from_body_m"] > 4.5
    assert any(p.startswith("layer 1 (sheet): off the body, its median vertex") for p in problems), problems


def test_a_layer_lying_on_the_body_is_not_off_it():
    _, reports, problems = _check(0.0)
    assert reports[0]["median_distance_from_body_m"] < 0.01
    assert not [p for p in problems if "off the body" in p], problems
