"""Settings of the demo's network side by side on the demo's data, with the same step budget and
seeds: the run's own config (``demo``) against variants that override some of its keys.

The masks phase is trained once per seed with the run's config and every variant's field and
covering phases start from that checkpoint (a variant may change the encoders, the sampling, the
inference grid: keys that leave the masks phase alone). Each run then infers the held-out
outfit's front view (as ``lgnprep run`` does) and is evaluated against its ground truth; the body
is also split by part (``body_parts.py``). Printed per variant and seed: the Chamfer distance (cm)
of each layer, the body's arms (ground truth to prediction, cm) and the field phases' seconds;
then the mean over the seeds with the spread (max - min) and each variant's ratio to ``demo``.
``--resolutions 64,128`` infers every trained run on each of those grids too (``NAME@128``);
``--keep DIR`` keeps each prediction (``DIR/NAME-SEED/``, its meshes and ``reconstruction.png``).

    .venv/bin/python bench/variants.py RUN --variant NAME:SECTION.KEY=VALUE[,SECTION.KEY=VALUE] ...
        [--seeds 0,1,2] [--resolutions 64,128] [--keep DIR]

``RUN``: the folder of ``lgnprep run pipelines/demo.yaml --out RUN`` (its shards, outfits and
``pipeline_config.yaml``). A value is read as YAML: ``--variant fine:data.sdf_points=2048,infer.resolution=128``.
"""

import argparse
import json
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import trimesh
import yaml
from body_parts import part_errors
from optimisers import evaluate_heldout

from lgnprep.config import PhaseConfig, load_config
from lgnprep.names import resolved_config


def parse_variant(text):
    """``NAME:SECTION.KEY=VALUE,...`` -> ``(name, {(section, key): value})``."""
    name, _, body = text.partition(":")
    overrides = {}
    for item in filter(None, body.split(",")):
        key, _, value = item.partition("=")
        section, _, field = key.partition(".")
        if not field or not value:
            raise SystemExit(f"--variant {text}: {item!r} is not SECTION.KEY=VALUE")
        overrides[section, field] = yaml.safe_load(value)
    return name, overrides


def variant_config(base, seed, phases, overrides):
    config = base
    for (section, key), value in overrides.items():
        config = config.replace(**{section: replace(getattr(config, section), **{key: value})})
    train = replace(config.train, seed=seed, phases=phases, checkpoint_every=10 ** 6)
    return config.replace(train=train)


def _keep(pred, to, outfit_id):
    from lgnprep.categories import preview_rgb
    from lgnprep.viz.meshes import contact_sheet

    shutil.copytree(pred, to, dirs_exist_ok=True)
    shown = []
    for path in sorted(to.glob("layer_*.ply")):
        mesh = trimesh.load(path, process=False, force="mesh")
        if len(mesh.faces):
            shown.append((np.asarray(mesh.vertices), np.asarray(mesh.faces), preview_rgb(path.stem.split("_", 2)[2])))
    contact_sheet(to / "reconstruction.png", [(f"{outfit_id} view 0 (held-out outfit)", shown)])


def main():
    from lgnprep.net.train import train

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--variant", action="append", default=[], help="NAME:SECTION.KEY=VALUE,...")
    parser.add_argument("--seeds", default="0", help="comma list of training seeds")
    parser.add_argument("--resolutions", default="", help="comma list of inference grids (default: each config's)")
    parser.add_argument("--keep", type=Path, help="keep the predictions here")
    parser.add_argument("--no-demo", action="store_true", help="skip the run's own config (measured before)")
    args = parser.parse_args()
    resolutions = [int(r) for r in args.resolutions.split(",") if r]
    base = load_config(args.run / resolved_config("pipeline"))
    steps = [PhaseConfig(p.name, p.steps) for p in base.train.phases]
    masks = [p for p in steps if p.name == "masks"]
    variants = ([] if args.no_demo else [("demo", {})]) + [parse_variant(v) for v in args.variant]
    seeds = [int(s) for s in args.seeds.split(",") if s]
    print(f"{args.run}: phases " + ", ".join(f"{p.name} {p.steps}" for p in steps)
          + f" (masks shared); seeds {seeds}; variants " + "; ".join(
              f"{n}: " + (", ".join(f"{s}.{k}={v}" for (s, k), v in o.items()) or "the run's config")
              for n, o in variants))
    results = {}  # (variant, seed) -> {layer: chamfer, "arms": cm, "seconds": s}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            shared = Path(tmp) / f"masks-{seed}"
            train(args.run / "shards", variant_config(base, seed, masks, {}), shared, log=lambda m: None)
            for name, overrides in variants:
                folder = Path(tmp) / f"{name}-{seed}"
                shutil.copytree(shared, folder)
                config = variant_config(base, seed, steps, overrides)
                start = time.perf_counter()
                train(args.run / "shards", config, folder, log=lambda m: None)
                seconds = time.perf_counter() - start
                for grid in resolutions or [None]:
                    label = name if grid is None else f"{name}@{grid}"
                    inferred = config if grid is None else config.replace(
                        infer=replace(config.infer, resolution=grid))
                    result = evaluate_heldout(args.run, inferred, folder, pred=f"pred-{label}")
                    row = {r["layer"]: r["chamfer_cm"] for r in result["layers"]}
                    row["arms"] = part_errors(folder / f"pred-{label}", args.run / "outfits" / result["outfit"])[
                        "arms"]["gt_to_pred_cm"]
                    row["seconds"] = seconds
                    results[label, seed] = row
                    if args.keep:
                        _keep(folder / f"pred-{label}", args.keep / f"{label}-{seed}", result["outfit"])
                    print(f"  seed {seed} {label:>10}: {seconds:6.1f} s; Chamfer (cm) "
                          + ", ".join(f"{k} {v:.2f}" for k, v in row.items() if k != "seconds"), flush=True)
    labels = [n if not resolutions else f"{n}@{g}" for n, _ in variants for g in resolutions or [None]]
    reference = labels[0]
    columns = [k for k in results[reference, seeds[0]] if k != "seconds"] + ["seconds"]  # reference: the first
    print(f"\nmean over {len(seeds)} seed(s) (spread max - min); ratio to {reference}:")
    summary = {}
    for name in labels:
        summary[name] = {}
        cells = []
        for column in columns:
            values = [results[name, s].get(column, np.nan) for s in seeds]
            mean = float(np.mean(values))
            base_mean = float(np.mean([results[reference, s][column] for s in seeds]))
            summary[name][column] = {"mean": mean, "spread": float(np.ptp(values)), "ratio": mean / base_mean}
            cells.append(f"{column} {mean:.2f} ({np.ptp(values):.2f}) x{mean / base_mean:.2f}")
        print(f"  {name:>10}: " + "; ".join(cells))
    print(json.dumps({"seeds": seeds, "variants": summary}))


if __name__ == "__main__":
    main()
