import numpy as np
import pytest
import yaml

from lgnprep.errors import LgnprepError
from lgnprep.categories import SLEEVE_ORDER
from lgnprep.outfits.rules import looseness_allowed, load_rules, sample_outfits, sleeves_allowed


def _library():
    garments = []
    for category in ("shirt", "coat", "dress"):
        for sleeve in ("none", "short", "long"):
            garments.append({"id": f"{category}_{sleeve}", "category": category, "sleeve": sleeve})
    garments += [{"id": "pant_long", "category": "pant", "length": "long"},
                 {"id": "skirt", "category": "skirt"}]
    return garments


def test_shipped_rules_and_covering_pairs():
    rules = load_rules()
    by_name = {c.name: c for c in rules.combinations}
    assert by_name["shirt_tucked_into_pant"].layers == ("shirt", "pant")
    assert by_name["shirt_tucked_into_pant"].covers == ((1, 0), (2, 0), (2, 1))
    assert by_name["shirt_over_pant"].layers == ("pant", "shirt")
    assert (3, 1) in by_name["shirt_pant_coat"].covers and (3, 2) in by_name["shirt_pant_coat"].covers


def test_sampled_outfits_obey_order_and_sleeve_rule():
    rules = load_rules()
    outfits = sample_outfits(_library(), rules, 500, np.random.default_rng(0))
    names = {c.name for c, _ in outfits}
    assert len(names) == len(rules.combinations)  # every combination is reachable
    for combination, garments in outfits:
        assert [g["category"] for g in garments] == list(combination.layers)
        sleeves = [SLEEVE_ORDER[g["sleeve"]] for g in garments if "sleeve" in g]
        assert sleeves == sorted(sleeves, reverse=True)  # inner never shorter than outer
    again = sample_outfits(_library(), rules, 500, np.random.default_rng(0))
    assert [[g["id"] for g in gs] for _, gs in again] == [[g["id"] for g in gs] for _, gs in outfits]


def test_sleeve_rule_truth():
    short, long_ = {"sleeve": "short"}, {"sleeve": "long"}
    assert sleeves_allowed([long_, short]) and not sleeves_allowed([short, long_])
    assert sleeves_allowed([short, {"length": "long"}, short])


def test_no_garment_is_tighter_than_one_it_covers():
    def fitted(gap, **meta):
        return {**meta, "fit": {"median_gap_m": gap}}

    dress, coat = fitted(0.06, category="dress"), fitted(0.04, category="coat")
    covers = ((1, 0), (2, 0), (2, 1))
    assert not looseness_allowed([dress, coat], covers)
    assert looseness_allowed([coat, dress], covers) and looseness_allowed([dress, coat], covers, "none")
    assert looseness_allowed([dress, {"category": "coat"}], covers)  # no fit record (imported): allowed
    assert looseness_allowed([dress, coat], ((1, 0), (2, 0)))  # not a covering pair
    rng = np.random.default_rng(1)
    library = [fitted(float(g), id=f"{c}{k}", category=c, **({"sleeve": "long"} if c != "pant" else {"length": "long"}))
               for k, g in enumerate(rng.uniform(0.01, 0.07, 12)) for c in ("shirt", "pant", "coat")]
    for combination, garments in sample_outfits(library, load_rules(), 300, rng):
        for outer, inner in combination.covers:
            if inner:
                assert garments[outer - 1]["fit"]["median_gap_m"] >= garments[inner - 1]["fit"]["median_gap_m"]


@pytest.mark.parametrize(
    "content, message",
    [
        ("combinations: [{name: a, layers: [shirt, hat]}]", "combination 'a': unknown category 'hat'"),
        ("combinations: [{name: a, layers: [shirt, shirt]}]", "appears twice"),
        ("combinations: [{name: a, layers: [shirt]}, {name: a, layers: [pant]}]", "name used twice"),
        ("combinations: [{name: a, layers: [shirt, pant], covers: [[1, 2]]}]", "need 0 <= inner < outer"),
        ("combinations: [{layers: [shirt]}]", "combination 1: needs 'name' and 'layers'"),
        ("sleeve_rule: sometimes\ncombinations: [{name: a, layers: [shirt]}]", "sleeve_rule 'sometimes'"),
        ("looseness_rule: tight\ncombinations: [{name: a, layers: [shirt]}]", "looseness_rule 'tight'"),
        ("combinations: []", "non-empty list"),
        ("combinations: [unclosed", "not valid YAML"),
    ],
)
def test_invalid_rule_files_get_clear_errors(tmp_path, content, message):
    path = tmp_path / "my_rules.yaml"
    path.write_text(content)
    with pytest.raises(LgnprepError, match="my_rules.yaml") as caught:
        load_rules(path)
    assert message in str(caught.value)


def test_library_without_a_usable_combination(tmp_path):
    path = tmp_path / "rules.yaml"
    path.write_text(yaml.safe_dump({"combinations": [{"name": "c", "layers": ["coat"]}]}))
    with pytest.raises(LgnprepError, match="no combination can be made"):
        sample_outfits([{"id": "p", "category": "pant"}], load_rules(path), 1, np.random.default_rng(0))
