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


def test_a_layer_that_falls_when_started_again_is_not_at_rest():
    """Started again from a result hanging 5 cm over the body, the sheet falls (free fall: 4.9 cm
    in the check's 0.1 s): too fast and too far, it is not at rest; lying on the body, it is."""
    from lgnprep.outfits.layered import OUTFIT_LIMITS

    _, reports, problems = _check(0.05)
    rest = reports[0]["rest_check"]
    assert rest["rest_fraction"] < OUTFIT_LIMITS["rest_fraction"] and rest["rest_drift_max_m"] > 0.02
    assert any(p.startswith("not at rest") for p in problems), problems
    _, reports, problems = _check(0.0)  # it takes up its contact with the body: 2 mm
    assert reports[0]["rest_check"]["rest_drift_max_m"] < OUTFIT_LIMITS["rest_drift_m"]
    assert not [p for p in problems if p.startswith("not at rest")], problems


@pytest.mark.parametrize("drift, at_rest", [(0.001, True), (0.005, False)])
def test_stirring_contacts_that_move_nothing_are_at_rest(monkeypatch, drift, at_rest):
    """A result whose restart leaves a tenth of its vertices over the settle speed (contacts
    taking up the weight again) is at rest if none moved farther than ``rest_drift_m`` (3 mm);
    one that moved farther is not."""
    from lgnprep.outfits import layered

    stirred = {"rest_frames": 6, "rest_fraction": 0.9, "rest_speed_p95_m_s": 0.03, "rest_drift_max_m": drift}
    monkeypatch.setattr(layered, "at_rest", lambda scene, settings: stirred)
    _, _, problems = _check(0.0)
    assert bool([p for p in problems if p.startswith("not at rest")]) is not at_rest, problems
