"""``lgnprep run PIPELINE.yaml --out DIR``: the whole chain, one config, one report.

Stages in order — garments (synthesize a library), combine, sample-fields, render-views, train
(the outfits of the last ``data.holdout_combinations`` combinations held out), infer (on the
front view of the first held-out outfit),
eval — each reading its own section of the config (:mod:`lgnprep.config`, the same sections
the stage commands read). Every stage records its resolved config beside its outputs and its
files in ``DIR/data_manifest.yaml``; ``DIR/report.html`` shows every stage with its pictures
and the metrics. Stages resume like the stand-alone commands.
"""

import contextlib
import functools
import json
import math
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from lgnprep.categories import preview_rgb
from lgnprep.config import Config, load_config
from lgnprep.names import (EVAL, FIELDS_CHECKS, GARMENTS_DIR, LOSS_PICTURE, MANIFEST, METRICS, OUTFITS_DIR, PRED_DIR,
                           PROJECTION, REPORT, RUN_DIR, SHARDS_DIR, STAGE_SECONDS, resolved_config)
from lgnprep.errors import LgnprepError
from lgnprep.io import manifest
from lgnprep.io.atomic import write_text
from lgnprep.run.executors import keep_workers


#: Outfit previews and rendered gallery strips shown in the report (sampled evenly from the run).
PREVIEWS = 12
GALLERY = 6
#: The config whose cost the report projects for this machine (beside the run's config, else the repository's).
PAPER = "paper.yaml"
PAPER_PACKAGED = "pipeline_paper.yaml"


def _quiet(message):
    return None


def _indented(message):
    return "\n".join("   " + line for line in str(message).splitlines())


def sample_evenly(items, count):
    """At most ``count`` of ``items``, evenly spread (first and last included)."""
    items = list(items)
    if len(items) <= count:
        return items
    picks = np.linspace(0, len(items) - 1, count).round().astype(int)
    return [items[i] for i in picks]


@dataclass
class Context:
    """What the stages of one run share: the config, the folders, the results so far."""

    config: Config
    out: Path
    results: list = field(default_factory=list)
    seeds: tuple = ()  # training seeds (``--seeds``); empty: the config's train.seed alone
    log: object = _quiet  # the stages' own lines and progress (lgnprep run: indented under the stage)

    @property
    def train_seeds(self):
        return tuple(self.seeds) or (self.config.train.seed,)

    def run_of(self, seed):
        """The training folder of one seed: ``run/`` for the first, ``run-seed<N>/`` for others."""
        return self.run if seed == self.train_seeds[0] else self.out / f"{RUN_DIR}-seed{seed}"

    def pred_of(self, seed):
        return self.pred if seed == self.train_seeds[0] else self.out / f"{PRED_DIR}-seed{seed}"

    @property
    def library(self):
        return self.out / GARMENTS_DIR

    @property
    def outfits(self):
        return self.out / OUTFITS_DIR

    @property
    def shards(self):
        return self.out / SHARDS_DIR

    @property
    def run(self):
        return self.out / RUN_DIR

    @property
    def pred(self):
        return self.out / PRED_DIR


def stage_garments(ctx):
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.cloth import ClothConfig
    from lgnprep.garments.library import manifest_entries
    from lgnprep.garments.show import library_sheet

    section = ctx.config.garments
    folders = synth_library(ctx.library, ctx.config.seed, section.count, section.spacing, log=ctx.log,
                            cloth=ClothConfig.of(section), workers=ctx.config.workers, threads=ctx.config.threads)
    library_sheet(ctx.library, ctx.library / "library.png")
    files = [f / name for f in folders for name in ("mesh.ply", "garment.yaml", "skinning.npz", "pattern.npy")
             if (f / name).exists()]
    return {"files": files, "pictures": [ctx.library / "library.png"], "summary": f"{len(folders)} garments",
            "inputs": {"garments": manifest_entries(ctx.library)}}


def stage_combine(ctx):
    from lgnprep.fields.inspect import outfit_covering
    from lgnprep.outfits.combine import combine
    from lgnprep.outfits.folder import read_meta
    from lgnprep.outfits.rules import load_rules

    section = ctx.config.combine
    records = combine(ctx.library, ctx.outfits, section, seed=ctx.config.seed, workers=ctx.config.workers,
                      threads=ctx.config.threads, log=ctx.log,
                      verify=functools.partial(outfit_covering, config=ctx.config.sample_fields))
    written = [r for r in records if r["status"] == "ok"]
    if not written:
        raise LgnprepError("combine wrote no outfit: " + "; ".join(r["reason"] for r in records))
    files = [p for r in written for p in sorted((ctx.outfits / r["id"]).iterdir())]
    body = read_meta(ctx.outfits / written[0]["id"])["body"]
    rules = load_rules(section.rules)
    rules_input = {"path": section.rules or "lgnprep/outfits/rules.yaml (shipped)", "source": rules.source}
    shown = sample_evenly(written, PREVIEWS)
    return {"files": files, "pictures": [ctx.outfits / r["id"] / "preview.png" for r in shown],
            "summary": f"{len(written)} outfits written, {len(records) - len(written)} rejected",
            "inputs": {"body": body, "rules": rules_input}, "written": [r["id"] for r in written]}


def _runner(ctx):
    """The shard stages' runner: the config's workers, and shards of at most 16 outfits made
    small enough to give every worker one (the demo's 19 outfits on 2 workers: 10 and 9, where
    shards of 16 left one worker idle after its 3 outfits)."""
    from lgnprep.outfits.folder import list_outfits
    from lgnprep.run.stage import RunnerOptions

    workers = max(1, ctx.config.workers or 1)
    per = RunnerOptions.outfits_per_shard
    per = max(1, min(per, math.ceil(len(list_outfits(ctx.outfits)) / workers)))
    return RunnerOptions(workers=ctx.config.workers, threads=ctx.config.threads, outfits_per_shard=per)


def stage_fields(ctx):
    from lgnprep.fields.inspect import inspect, shard_checks
    from lgnprep.fields.stage import sample_fields

    reports = sample_fields(ctx.outfits, ctx.shards, ctx.config.sample_fields, _runner(ctx), ctx.config.seed,
                            log=ctx.log)
    failed = [k for r in reports for k in r["failed"]]
    if failed:
        raise LgnprepError(f"sample-fields failed for {', '.join(failed)}")
    paths = sorted(ctx.shards.glob("fields-*.h5"))
    _, problems = inspect(paths[0], ctx.shards / "fields_slice.png", log=_quiet)
    checks = [shard_checks(path) for path in paths]  # every shard, for the report
    write_text(ctx.shards / FIELDS_CHECKS, json.dumps(checks, indent=1))
    failing = [f"{path.name}: {failure}" for path in paths for failure in inspect(path, log=_quiet)[1]]
    if failing:  # the chain does not train on ground truth that breaks the covering relation
        raise LgnprepError(f"{len(failing)} covering checks failed (lgnprep inspect): " + "; ".join(failing[:5])
                           + ("" if len(failing) <= 5 else f"; and {len(failing) - 5} more"))
    return {"files": paths + [ctx.shards / FIELDS_CHECKS], "pictures": [ctx.shards / "fields_slice.png"],
            "summary": f"{len(paths)} field shards; covering check of the first: "
                       + ("ok" if not problems else "; ".join(problems))}


def stage_views(ctx):
    from lgnprep.io.shards import index_shards
    from lgnprep.render.stage import VIEWS, contact_sheet, gallery_strip, render_views
    from lgnprep.run.stage import stage_seed

    render_views(ctx.outfits, ctx.shards, ctx.config.render_views, _runner(ctx), ctx.config.seed, log=ctx.log)
    paths = sorted(ctx.shards.glob("views-*.h5"))
    index = index_shards(ctx.shards)
    first = sorted(index)[0]
    contact_sheet(index[first][1], first, ctx.shards / "views_sheet.png")
    gallery = []
    for outfit_id in sample_evenly(sorted(index), GALLERY):
        gallery.append(ctx.shards / "gallery" / f"{outfit_id}.png")
        gallery_strip(ctx.outfits / outfit_id, gallery[-1], ctx.config.render_views,
                      stage_seed(VIEWS.name, ctx.config.seed, outfit_id))
    return {"files": paths, "pictures": [ctx.shards / "views_sheet.png"], "gallery": gallery,
            "summary": f"{len(paths)} view shards"}


def stage_train(ctx):
    from dataclasses import replace

    from lgnprep.net.train import train

    files = []
    for seed in ctx.train_seeds:
        config = ctx.config.replace(train=replace(ctx.config.train, seed=seed))
        files += [train(ctx.shards, config, ctx.run_of(seed), log=ctx.log), ctx.run_of(seed) / METRICS]
    seeds = ctx.train_seeds
    seeds = f" ({len(seeds)} seeds: {', '.join(map(str, seeds))})" if len(seeds) > 1 else ""
    return {"files": files, "pictures": [ctx.run / LOSS_PICTURE],
            "summary": f"checkpoint {files[0].relative_to(ctx.out)}{seeds}"}


def stage_infer(ctx):
    from lgnprep.io.shards import index_shards
    from lgnprep.net.data import split_outfits
    from lgnprep.net.infer import infer, load_model, write_meshes
    from lgnprep.outfits.folder import categories, covers, read_meta
    from lgnprep.render.stage import read_views
    from lgnprep.viz.meshes import contact_sheet

    index = index_shards(ctx.shards)
    held = split_outfits(sorted(index), ctx.config.data.holdout_combinations)[1]
    outfit_id = held[0] if held else sorted(index)[0]
    holdout = (ctx.config.data.holdout_views or [0])[0]
    data = read_views(index[outfit_id][1], outfit_id)
    meta = read_meta(ctx.outfits / outfit_id)
    layers = categories(meta)
    files = []
    for seed in reversed(ctx.train_seeds):  # the first seed's meshes last: they are the ones shown
        model, _ = load_model(ctx.run_of(seed) / "checkpoints" / "last.pt")
        meshes, _ = infer(model, data["rgb"][holdout], data["segmentation"][holdout],
                          data["calib"][holdout].astype(np.float64), layers, covers(meta),
                          ctx.config.infer.resolution, ctx.config.infer.epsilon)
        files = write_meshes(ctx.pred_of(seed), meshes, layers, outfit_id) + files
    shown = [(v, f, preview_rgb(layers[k])) for k, (v, f) in meshes.items() if len(f)]
    seen = "held-out outfit" if held else "an outfit trained on"
    contact_sheet(ctx.pred / "reconstruction.png", [(f"{outfit_id} view {holdout} ({seen})", shown)])
    return {"files": files, "pictures": [ctx.pred / "reconstruction.png"],
            "summary": f"{outfit_id}, view {holdout}: {len(files)} layers", "outfit": outfit_id}


def stage_eval(ctx):
    from lgnprep.net.evaluate import evaluate, format_report, over_seeds

    outfit_id = ctx.results[-1]["outfit"]
    runs = {}
    for seed in ctx.train_seeds:
        runs[seed] = evaluate(ctx.pred_of(seed), ctx.outfits / outfit_id)
        if seed != ctx.train_seeds[0]:
            write_text(ctx.pred_of(seed) / EVAL, json.dumps(runs[seed], indent=1))
    result = over_seeds(runs)  # pred/eval.json: the mean and spread over the seeds (one: its own figures)
    write_text(ctx.pred / EVAL, json.dumps(result, indent=1))
    return {"files": [ctx.pred / EVAL], "pictures": [], "summary": format_report(result), "metrics": result}


def paper_config(config_path):
    """The paper config whose cost the report projects: ``paper.yaml`` beside the run's config,
    else the packaged one (``lgnprep/presets/pipeline_paper.yaml``, which ``pipelines/paper.yaml``
    links to; shipped in the wheel as package data)."""
    beside = Path(config_path).with_name(PAPER)
    if beside.exists():
        return beside
    return Path(str(resources.files("lgnprep.presets").joinpath(PAPER_PACKAGED)))


def project_paper(ctx, config_path):
    """:func:`lgnprep.projection.project` for this run (the outfit with the most layers is
    timed: the costliest kind), or ``{"skipped": why}``."""
    from lgnprep.outfits.combine import read_seconds
    from lgnprep.outfits.folder import read_meta
    from lgnprep.projection import project

    paper = paper_config(config_path)
    stage = next(r for r in ctx.results if r["name"] == "combine")
    written = stage["written"]
    richest = max(written, key=lambda o: (len(read_meta(ctx.outfits / o)["layers"]), o))
    seconds = read_seconds(ctx.outfits)  # seconds of work per outfit (else the stage's wall time per worker)
    timed = [seconds[o] for o in written if o in seconds]
    per_outfit = float(np.mean(timed)) if timed else stage["seconds"] * max(1, ctx.config.workers) / len(written)
    result = project(paper, ctx.outfits / richest, per_outfit, ctx.config.garments.spacing)
    return dict(result, config=str(paper), outfit=richest)


STAGES = (("garments", stage_garments), ("combine", stage_combine), ("sample-fields", stage_fields),
          ("render-views", stage_views), ("train", stage_train), ("infer", stage_infer), ("eval", stage_eval))


def run_pipeline(config_path, out, log=print, seeds=()):
    """Run every stage of the pipeline config into ``out``; returns the stage results.
    ``seeds``: training seeds; the network is trained, inferred and evaluated once per seed, and
    ``pred/eval.json`` holds the mean and spread (default: the config's ``train.seed``)."""
    from lgnprep.report import write_report

    config = load_config(config_path)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / resolved_config("pipeline"), yaml.safe_dump(config.as_dict(), sort_keys=False))
    ctx = Context(config, out, seeds=tuple(seeds), log=lambda message: log(_indented(message)))
    manifest_path = out / MANIFEST
    with contextlib.ExitStack() as workers:
        workers.enter_context(keep_workers())  # one process pool for the data stages
        run_start = time.perf_counter()
        for number, (name, function) in enumerate(STAGES, start=1):
            if name == "train":
                workers.close()  # training runs here: the idle workers' memory back first
            log(f"== stage {number}/{len(STAGES)}: {name} ({time.perf_counter() - run_start:.0f} s into the run)")
            start = time.perf_counter()
            result = function(ctx)
            result.update(name=name, seconds=time.perf_counter() - start)
            ctx.results.append(result)
            manifest.record(manifest_path, name, result.get("files", []), result.get("inputs"))
            log(f"   {name}: {result['seconds']:.1f} s, {len(result.get('files', []))} files")
    log("== projection")
    projection = project_paper(ctx, Path(config_path))
    write_text(out / PROJECTION, json.dumps(projection, indent=1))
    write_text(out / STAGE_SECONDS, json.dumps({r["name"]: r["seconds"] for r in ctx.results}, indent=1))
    write_report(out / REPORT, ctx.results, out, config_path)
    log(f"wrote {out / REPORT} and {manifest_path}")
    return ctx.results
