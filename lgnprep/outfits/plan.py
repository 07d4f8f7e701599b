"""What ``lgnprep combine`` makes, planned in the main process: garment combinations drawn from
the library by the combination rules, each in each pose, as frozen :class:`OutfitSpec` records (light:
the garments by reference; the posing is done by the worker that makes the outfit,
:func:`lgnprep.outfits.posing.pose_job`)."""

from dataclasses import dataclass

import numpy as np

from lgnprep.appearance.colour import skin_tone
from lgnprep.appearance.fabric import check_fabric
from lgnprep.appearance.hair import sample_hair
from lgnprep.appearance.lighting import sample_lights
from lgnprep.body.anny_body import PHENOTYPE_LABELS, check_phenotype, sample_phenotype
from lgnprep.body.poses import pose_names
from lgnprep.errors import LgnprepError
from lgnprep.garments.library import list_library, load_garment
from lgnprep.io.safety import quote
from lgnprep.outfits.rules import load_rules, sample_outfits
from lgnprep.run.seeds import derive_seed


@dataclass(frozen=True)
class OutfitSpec:
    """One outfit to make: a combination in one pose, not yet posed."""

    id: str  # o<combination index>_<pose>
    combination: str  # the rule's name
    pose: str
    covers: tuple  # ((outer layer, inner layer), ...): layer 0 is the body
    seed: int  # the run's
    outfit_seed: int  # the combination's (the same in all its poses)
    phenotype: dict  # anny's parameters, or None for its defaults
    appearance: dict  # skin_rgb, hair, lights (:func:`outfit_appearance`)
    garments: tuple  # the Garments worn, inside out

    @property
    def garment_faces(self):
        """The outfit's size (its garments' faces): the largest are handed out first."""
        return sum(len(g.faces) for g in self.garments)


def parse_body_params(text):
    """``None``/``"default"`` (anny's defaults), ``"random"`` or ``"gender=0.3,weight=0.6"``."""
    if text in (None, "", "default"):
        return "default"
    if text == "random":
        return "random"
    values = {}
    for item in text.split(","):
        key, _, value = item.partition("=")
        key = key.strip()
        if key not in PHENOTYPE_LABELS:
            raise LgnprepError(f"--body-params {text!r}: unknown parameter {key!r} "
                               f"(expected {', '.join(PHENOTYPE_LABELS)}, or 'random')")
        try:
            values[key] = float(value)
        except ValueError:
            raise LgnprepError(f"--body-params {text!r}: {key}={value!r} is not a number")
    return check_phenotype(values)


def outfit_appearance(seed):
    """Skin tone, hair and light rig of one combination (the same in all its poses)."""
    rng = np.random.default_rng(seed)
    return {"skin_rgb": [float(c) for c in skin_tone(rng)], "hair": sample_hair(rng), "lights": sample_lights(rng)}


def plan_specs(library, poses, count, seed, body_params="default", rules_path=None, log=print):
    """Every outfit to make (:class:`OutfitSpec`): combinations drawn from the library with the
    rules, each in each of ``poses`` (a count of the library's first poses or their names, as
    :meth:`lgnprep.config.CombineConfig.check` has validated them), with its phenotype,
    appearance and garments."""
    rules = load_rules(rules_path)
    poses = resolve_poses(poses)
    garments = {}
    for folder in list_library(library):
        garment = check_worn(load_garment(folder))
        garments[garment.id] = garment
    drawn = sample_outfits([g.meta for g in garments.values()], rules, count, np.random.default_rng(seed))
    specs = []
    for index, (combination, chosen) in enumerate(drawn):
        outfit_seed = derive_seed(seed, f"outfit-{index}")
        if body_params == "random":
            phenotype = sample_phenotype(np.random.default_rng(outfit_seed))
        elif body_params == "default":
            phenotype = None
        else:
            phenotype = body_params
        appearance = outfit_appearance(derive_seed(outfit_seed, "appearance"))
        worn = [garments[meta["id"]] for meta in chosen]
        for pose in poses:
            specs.append(OutfitSpec(
                id=f"o{index:04d}_{pose}", combination=combination.name, pose=pose,
                covers=tuple(tuple(pair) for pair in combination.covers), seed=seed, outfit_seed=outfit_seed,
                phenotype=phenotype, appearance=appearance, garments=tuple(worn)))
    log(f"planned {len(specs)} outfits: {len(drawn)} combinations x {len(poses)} poses ({', '.join(poses)})")
    return specs


#: Characters of a ``garment.yaml`` text that every outfit copies (``source``, ``licence``): an
#: outfit.json of many layers stays far below the limit its reader enforces
#: (:data:`lgnprep.io.safety.MAX_TEXT_BYTES`).
MAX_COPIED_CHARS = 2000


def check_worn(garment):
    """``garment`` (a :class:`~lgnprep.garments.library.Garment`), with what an outfit copies
    from it checked before any outfit is made: its ``source`` and ``licence`` texts (at most
    :data:`MAX_COPIED_CHARS`) and its ``appearance`` (:func:`~lgnprep.appearance.fabric.check_fabric`;
    :func:`~lgnprep.garments.library.load_garment` has checked its texture coordinates). An error
    names the file and the key: a later stage never meets a value that no rerun can repair."""
    meta_path = garment.path / "garment.yaml"
    for key in ("source", "licence"):
        value = garment.meta.get(key)
        if not isinstance(value, str) or len(value) > MAX_COPIED_CHARS:
            size = f"{len(value):,} characters" if isinstance(value, str) else type(value).__name__
            raise LgnprepError(f"{meta_path}: key {key!r}: expected a text of at most {MAX_COPIED_CHARS:,} "
                               f"characters (every outfit copies it), got {size}")
    appearance = garment.meta.get("appearance")
    if appearance is not None and (not isinstance(appearance, dict) or set(appearance) - {"fabric"}):
        raise LgnprepError(f"{meta_path}: key 'appearance': expected a mapping holding 'fabric', got "
                           f"{quote(sorted(map(str, appearance)) if isinstance(appearance, dict) else appearance)}")
    check_fabric(garment.fabric, meta_path)
    return garment


def resolve_poses(poses):
    """``7`` -> the library's first 7 pose names; a list of names as it is."""
    return pose_names()[:poses] if isinstance(poses, int) else list(poses)
