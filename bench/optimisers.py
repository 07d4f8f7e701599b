"""The two optimisers of ``lgn train`` side by side on the demo's data, with the same step budget:
``joint`` (one Adam, one summed step per batch) and ``authors`` (an Adam per layer holding the
shared encoder, L1, IGR and GIF steps per item and layer: ``train.optimiser``, docs/net.md).

The masks phase is the same for both (one Adam in either scheme): it is trained once per seed,
and each optimiser's field and covering phases start from that checkpoint. Each run then infers
the held-out outfit (the front view, as ``lgnprep run`` does) and is evaluated against its ground
truth. Printed: per seed and layer the Chamfer distance (cm) of each optimiser, their mean over
the seeds with the spread (max - min), the ratio authors / joint, and the seconds of the field
phases (with their ratio: the machine's speed cancels out).

    .venv/bin/python bench/optimisers.py RUN [--fields 800] [--cov 100] [--seeds 0,1,2]

``RUN``: the folder of ``lgnprep run pipelines/demo.yaml --out RUN`` (its shards, outfits and
``pipeline_config.yaml``). The defaults are the demo's steps.
"""

import argparse
import json
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from lgnprep.config import PhaseConfig, load_config
from lgnprep.names import resolved_config


def _config(run, seed, masks, fields, cov, optimiser):
    config = load_config(Path(run) / resolved_config("pipeline"))
    phases = [PhaseConfig("masks", masks)] + ([PhaseConfig("fields", fields), PhaseConfig("cov", cov)]
                                              if optimiser else [])
    train = replace(config.train, seed=seed, phases=phases, optimiser=optimiser or "joint",
                    checkpoint_every=10 ** 6)
    return config.replace(train=train)


def evaluate_heldout(run, config, folder, pred="pred"):
    """Infer the held-out outfit's front view with ``folder``'s last checkpoint into
    ``folder/pred``; its evaluation."""
    from lgnprep.io.shards import index_shards
    from lgnprep.net.data import split_outfits
    from lgnprep.net.evaluate import evaluate
    from lgnprep.net.infer import infer, load_model, write_meshes
    from lgnprep.outfits.folder import categories, covers, read_meta
    from lgnprep.render.stage import read_views

    shards, outfits = Path(run) / "shards", Path(run) / "outfits"
    index = index_shards(shards)
    outfit_id = split_outfits(sorted(index), config.data.holdout_combinations)[1][0]
    data = read_views(index[outfit_id][1], outfit_id)
    meta = read_meta(outfits / outfit_id)
    layers = categories(meta)
    model, _ = load_model(folder / "checkpoints" / "last.pt")
    meshes, _ = infer(model, data["rgb"][0], data["segmentation"][0], data["calib"][0].astype(np.float64), layers,
                      covers(meta), config.infer.resolution, config.infer.epsilon)
    write_meshes(folder / pred, meshes, layers)
    return evaluate(folder / pred, outfits / outfit_id)


def main():
    from lgnprep.net.train import train

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--fields", type=int, default=None, help="field steps (default: the run's)")
    parser.add_argument("--cov", type=int, default=None, help="covering steps (default: the run's)")
    parser.add_argument("--seeds", default="0", help="comma list of training seeds")
    args = parser.parse_args()
    base = load_config(args.run / resolved_config("pipeline"))
    steps = {p.name: p.steps for p in base.train.phases}
    masks, fields = steps.get("masks", 0), args.fields or steps.get("fields", 0)
    cov = args.cov if args.cov is not None else steps.get("cov", 0)
    seeds = [int(s) for s in args.seeds.split(",") if s]
    print(f"{args.run}: masks {masks} steps (shared), then fields {fields} + cov {cov} steps per optimiser; "
          f"seeds {seeds}")
    results = {}  # (optimiser, seed) -> (per layer chamfer cm, seconds)
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            shared = Path(tmp) / f"masks-{seed}"
            train(args.run / "shards", _config(args.run, seed, masks, 0, 0, None), shared, log=lambda m: None)
            for optimiser in ("joint", "authors"):
                folder = Path(tmp) / f"{optimiser}-{seed}"
                shutil.copytree(shared, folder)
                config = _config(args.run, seed, masks, fields, cov, optimiser)
                start = time.perf_counter()
                train(args.run / "shards", config, folder, log=lambda m: None)
                seconds = time.perf_counter() - start
                result = evaluate_heldout(args.run, config, folder)
                chamfer = {row["layer"]: row["chamfer_cm"] for row in result["layers"]}
                results[optimiser, seed] = (chamfer, seconds)
                print(f"  seed {seed} {optimiser:>7}: {seconds:6.1f} s; Chamfer (cm) "
                      + ", ".join(f"{k} {v:.2f}" for k, v in chamfer.items()), flush=True)
    layers = list(results["joint", seeds[0]][0])
    print(f"\nmean over {len(seeds)} seed(s) (spread max - min), cm:")
    summary = {}
    for layer in layers:
        row = {}
        for optimiser in ("joint", "authors"):
            values = [results[optimiser, s][0][layer] for s in seeds]
            row[optimiser] = (float(np.mean(values)), float(np.ptp(values)))
        summary[layer] = row
        print(f"  {layer:>6}: joint {row['joint'][0]:.2f} ({row['joint'][1]:.2f}), authors {row['authors'][0]:.2f} "
              f"({row['authors'][1]:.2f}); authors / joint {row['authors'][0] / row['joint'][0]:.2f}")
    joint_s = np.mean([results["joint", s][1] for s in seeds])
    authors_s = np.mean([results["authors", s][1] for s in seeds])
    print(f"  field phases: joint {joint_s:.0f} s, authors {authors_s:.0f} s per run (authors / joint "
          f"{authors_s / joint_s:.2f}x)")
    print(json.dumps({"steps": {"masks": masks, "fields": fields, "cov": cov}, "seeds": seeds, "layers": summary}))


if __name__ == "__main__":
    main()
