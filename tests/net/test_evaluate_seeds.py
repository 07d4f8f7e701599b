"""Held-out figures pooled over training seeds (lgnprep.net.evaluate.over_seeds)."""

import pytest

from lgnprep.errors import LgnprepError
from lgnprep.net.evaluate import format_report, over_seeds


def _result(outfit, body, dress, penetration):
    return {"outfit": outfit, "layers": [{"layer": "body", "p2s_cm": body, "chamfer_cm": body + 1},
                                         {"layer": "dress", "p2s_cm": dress, "chamfer_cm": dress + 1}],
            "penetration": [{"pair": ["dress", "body"], "penetration_cm": penetration, "crossings": int(penetration)}]}


def test_mean_spread_and_each_seed():
    pooled = over_seeds({0: _result("o1", 2.0, 5.0, 0.0), 1: _result("o1", 4.0, 5.5, 2.0),
                         2: _result("o1", 3.0, 6.5, 1.0)})
    body, dress = pooled["layers"]
    assert pooled["seeds"] == [0, 1, 2] and pooled["outfit"] == "o1"
    assert body["p2s_cm"] == pytest.approx(3.0) and body["p2s_cm_spread"] == pytest.approx(2.0)
    assert body["chamfer_cm_per_seed"] == [3.0, 5.0, 4.0]
    assert dress["chamfer_cm"] == pytest.approx(6.666666, abs=1e-5) and dress["chamfer_cm_spread"] == pytest.approx(1.5)
    (pair,) = pooled["penetration"]
    assert pair["penetration_cm"] == pytest.approx(1.0) and pair["penetration_cm_max"] == 2.0 and pair["crossings"] == 2
    assert "mean over 3 training seeds (0, 1, 2)" in format_report(pooled)
    single = over_seeds({7: _result("o1", 2.0, 5.0, 0.0)})
    assert single["layers"][0]["chamfer_cm_spread"] == 0.0 and "spread" not in format_report(single)


def test_runs_of_different_outfits_are_not_pooled():
    with pytest.raises(LgnprepError, match="different outfits cannot be pooled: o1, o2"):
        over_seeds({0: _result("o1", 2.0, 5.0, 0.0), 1: _result("o2", 2.0, 5.0, 0.0)})


def test_a_run_without_a_layer_is_named_not_averaged():
    missing = _result("o1", 3.0, 0.0, 0.0)
    missing["layers"] = missing["layers"][:1]
    pooled = over_seeds({0: _result("o1", 2.0, 5.0, 0.0), 4: missing})
    body, dress = pooled["layers"]
    assert body["missing_seeds"] == [] and body["p2s_cm"] == pytest.approx(2.5)
    assert dress["missing_seeds"] == [4] and dress["p2s_cm"] == 5.0 and dress["p2s_cm_per_seed"] == [5.0]
    assert "no surface from seed 4" in format_report(pooled)
