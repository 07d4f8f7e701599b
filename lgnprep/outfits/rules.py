"""Combination rules (data in ``rules.yaml``, overridable) and sampling of valid outfits."""

from dataclasses import dataclass
from importlib import resources

from lgnprep.io.safety import load_yaml, read_text

from lgnprep.errors import LgnprepError
from lgnprep.categories import CATEGORIES, SLEEVE_ORDER

SLEEVE_RULES = ("inner_not_shorter", "none")
LOOSENESS_RULES = ("outer_not_tighter", "none")


@dataclass(frozen=True)
class Combination:
    """One allowed outfit shape: categories inside out and the covering pairs."""

    name: str
    layers: tuple  # categories of layers 1..N
    covers: tuple  # ((outer, inner), ...) layer numbers, body = 0


@dataclass(frozen=True)
class Rules:
    combinations: tuple
    sleeve_rule: str
    source: str
    looseness_rule: str = "outer_not_tighter"


def _error(source, where, message):
    return LgnprepError(f"{source}: {where}: {message}")


def parse_rules(data, source):
    """Validate a rules mapping (as read from YAML); errors name ``source`` and the entry."""
    if not isinstance(data, dict) or "combinations" not in data:
        raise LgnprepError(f"{source}: expected a mapping with a 'combinations' list")
    sleeve_rule = data.get("sleeve_rule", "inner_not_shorter")
    if sleeve_rule not in SLEEVE_RULES:
        raise LgnprepError(f"{source}: sleeve_rule {sleeve_rule!r} (expected one of {', '.join(SLEEVE_RULES)})")
    looseness_rule = data.get("looseness_rule", "outer_not_tighter")
    if looseness_rule not in LOOSENESS_RULES:
        raise LgnprepError(f"{source}: looseness_rule {looseness_rule!r} "
                           f"(expected one of {', '.join(LOOSENESS_RULES)})")
    entries = data["combinations"]
    if not isinstance(entries, list) or not entries:
        raise LgnprepError(f"{source}: 'combinations' must be a non-empty list")
    combinations, names = [], set()
    for number, entry in enumerate(entries, start=1):
        where = f"combination {number}"
        if not isinstance(entry, dict) or "name" not in entry or "layers" not in entry:
            raise _error(source, where, "needs 'name' and 'layers'")
        name = str(entry["name"])
        where = f"combination {name!r}"
        if name in names:
            raise _error(source, where, "name used twice")
        names.add(name)
        layers = entry["layers"]
        if not isinstance(layers, list) or not layers:
            raise _error(source, where, "'layers' must be a non-empty list of categories")
        for category in layers:
            if category not in CATEGORIES:
                raise _error(source, where, f"unknown category {category!r} (expected {', '.join(CATEGORIES)})")
        if len(set(layers)) != len(layers):
            raise _error(source, where, "a category appears twice")
        count = len(layers)
        if "covers" in entry:
            covers = []
            for pair in entry["covers"]:
                if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(k, int) for k in pair)):
                    raise _error(source, where, f"covers entry {pair!r} is not [outer, inner]")
                outer, inner = pair
                if not (0 <= inner < outer <= count):
                    raise _error(source, where, f"covers {pair}: need 0 <= inner < outer <= {count}")
                covers.append((outer, inner))
            covers += [(j, 0) for j in range(1, count + 1) if (j, 0) not in covers]
        else:
            covers = [(j, i) for j in range(1, count + 1) for i in range(j)]
        combinations.append(Combination(name, tuple(layers), tuple(sorted(set(covers)))))
    return Rules(tuple(combinations), sleeve_rule, str(source), looseness_rule)


def load_rules(path=None):
    """The shipped rules, or a user's rules file."""
    if path is None:
        text, source = resources.files("lgnprep.outfits").joinpath("rules.yaml").read_text(), "rules.yaml"
    else:
        text, source = read_text(path, "rules file"), str(path)
    return parse_rules(load_yaml(text, source), source)


def sleeves_allowed(garments, rule="inner_not_shorter"):
    """True if no sleeved layer is shorter-sleeved than a sleeved layer outside it.

    ``garments`` are metadata dicts inside out.
    """
    if rule == "none":
        return True
    lengths = [SLEEVE_ORDER[g["sleeve"]] for g in garments if g.get("sleeve") is not None]
    return all(inner >= outer for inner, outer in zip(lengths, lengths[1:]))


def looseness_allowed(garments, covers, rule="outer_not_tighter"):
    """True if no garment lies closer to the body (its ``fit.median_gap_m`` in the making pose)
    than a garment it covers: draped one by one, a tight coat over a loose dress had the dress
    pushed in by up to 25 cm. ``garments`` inside out (layer k = ``garments[k - 1]``);
    ``covers``: the combination's ``(outer, inner)`` layer numbers; garments without a fit
    record (imported, MakeHuman) pass."""
    if rule == "none":
        return True
    for outer, inner in covers:
        if inner == 0:
            continue
        gaps = [(garments[k - 1].get("fit") or {}).get("median_gap_m") for k in (outer, inner)]
        if None not in gaps and gaps[0] < gaps[1]:
            return False
    return True


def sample_outfits(garments, rules, count, rng, max_tries=1000):
    """Draw ``count`` valid outfits from a library.

    Parameters
    ----------
    garments : list of dict
        Library metadata (``garment.yaml`` contents), each with ``id`` and ``category``.
    rules : Rules
    count : int
    rng : numpy.random.Generator

    Returns
    -------
    list of (Combination, list of garment dicts inside out)
    """
    by_category = {c: [g for g in garments if g["category"] == c] for c in CATEGORIES}
    usable = [c for c in rules.combinations if all(by_category[k] for k in c.layers)]
    if not usable:
        raise LgnprepError(f"{rules.source}: no combination can be made from this library")
    outfits = []
    for _ in range(count):
        for _ in range(max_tries):
            combination = usable[rng.integers(len(usable))]
            chosen = [by_category[k][rng.integers(len(by_category[k]))] for k in combination.layers]
            if sleeves_allowed(chosen, rules.sleeve_rule) and looseness_allowed(chosen, combination.covers,
                                                                                rules.looseness_rule):
                outfits.append((combination, chosen))
                break
        else:
            raise LgnprepError(f"{rules.source}: no outfit obeys the sleeve and looseness rules after {max_tries} "
                               "draws")
    return outfits
