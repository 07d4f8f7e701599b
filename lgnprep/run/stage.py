"""The shard runner: one mechanism for every stage that turns outfits into HDF5 shards.

A stage declares what it is (:class:`ShardStage`: its name, config class, per-outfit work
function and the datasets a shard of it holds); :func:`run_stage` does the rest for any of
them: plans shards (``outfits_per_shard`` outfits each, in sorted id order), skips shards that
are complete for this config (checksums included), hands the rest to an executor (one task per
shard: the task processes its outfits one after another and writes the shard file itself, one
writer per file), shows progress, and records failures. A failing outfit is reported by id
with its error and left out; its shard records the failure and is redone by the next run.
"""

import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

from lgnprep.errors import ConfigError
from lgnprep.io.atomic import write_text
from lgnprep.io.safety import remove_stale_temps
from lgnprep.io.shards import check_values, root_attributes, shard_is_complete, shard_name, write_shard
from lgnprep.names import resolved_config
from lgnprep.run.executors import as_finished, make_executor
from lgnprep.run.progress import Progress
from lgnprep.run.seeds import derive_seed


@dataclass(frozen=True)
class ShardStage:
    """What one shard-writing stage is; module-level instances pickle by reference.

    Attributes
    ----------
    name : str
        ``"fields"`` or ``"views"``: the shard file prefix, the seed key, the config file name.
    config_class : type
        A dataclass of :mod:`lgnprep.config` with ``from_dict`` and ``as_dict``.
    work : callable
        ``work(folder, config, seed, timings) -> dict``: every array of one outfit.
    datasets : tuple of str
        The datasets one outfit's group holds.
    prefix : str
        Their path prefix inside ``/outfits/<id>/`` (``""`` or ``"views/"``).
    """

    name: str
    config_class: type
    work: object
    datasets: tuple
    prefix: str = ""


@dataclass(frozen=True)
class RunnerOptions:
    """How a stage runs (the runner flags of every stage command, ``lgnprep/cli/common.py``)."""

    workers: int = 1
    scheduler: str = None
    local_cluster: bool = False
    shard: tuple = None  # (i, n): only shards with index = i mod n
    outfits_per_shard: int = 16
    threads: int = 0  # per worker (lgnprep.run.executors.threads_per_worker; 0: the cores shared out)


def section(config, config_class):
    """A stage's config section: ``config`` itself if it is one, a mapping read once by
    ``config_class.from_dict``, or the defaults for None."""
    if isinstance(config, config_class):
        return config
    return config_class.from_dict(config or {})


def parse_shard(text):
    """``"i/n"`` -> ``(i, n)`` with ``0 <= i < n``; a one-line error otherwise."""
    index, _, count = str(text).partition("/")
    try:
        index, count = int(index), int(count)
    except ValueError:
        index, count = -1, 0
    if not 0 <= index < count:
        raise ConfigError(f"--shard {text!r}: expected i/n with 0 <= i < n")
    return index, count


def stage_seed(name, seed, outfit_id):
    """The seed stage ``name`` gives outfit ``outfit_id`` of a run seeded ``seed``."""
    return derive_seed(seed, f"{name}-{outfit_id}")


def config_hash(config, seed, outfits_per_shard):
    text = json.dumps({"config": config, "seed": seed, "outfits_per_shard": outfits_per_shard}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def build_shard(stage, path, folders, config, config_text, seed, hash_, index, count):
    """Task: process every outfit of one shard and write it (``config``: the stage's section,
    ``config_text``: its JSON as recorded). Returns a report dict."""
    start = time.perf_counter()
    results, failed, timings = [], {}, {}
    for folder in folders:
        outfit_id = Path(folder).name
        outfit_seed = stage_seed(stage.name, seed, outfit_id)
        try:
            result = stage.work(folder, config, outfit_seed, timings)
            check_values(outfit_id, result, stage.datasets, stage.prefix)  # a NaN never reaches a shard
        except Exception as error:  # noqa: BLE001 - reported by id, the others go on
            failed[outfit_id] = f"{type(error).__name__}: {error}"
            continue
        result["seed"] = outfit_seed
        results.append(result)
    extra = {"config": config_text, "seed": seed,
             "failed": json.dumps(failed), "complete_outfits": len(results)}
    attrs = root_attributes(stage.name, hash_, count, index, extra)
    write_shard(path, results, attrs, datasets=stage.datasets, prefix=stage.prefix)
    return {"shard": str(path), "outfits": len(results), "failed": failed,
            "seconds": time.perf_counter() - start, "timings": timings}


def shard_cost(folders):
    """How much work a shard is, for scheduling: the bytes of its outfits' files (their meshes)."""
    return sum(p.stat().st_size for f in folders for p in Path(f).iterdir() if p.is_file())


def plan_shards(stage, folders, out, hash_, runner):
    """``(todo, count, mine)``: the shards of this run still to write, ``[(path, folders,
    index)]``, the number of shards of the whole stage, and how many of them this run owns
    (``runner.shard``: every n-th)."""
    per = runner.outfits_per_shard
    count = math.ceil(len(folders) / per)
    mine = range(count) if runner.shard is None else range(runner.shard[0], count, runner.shard[1])
    todo = []
    for index in mine:
        chunk = [str(f) for f in folders[index * per:(index + 1) * per]]
        path = Path(out) / shard_name(index, count, prefix=stage.name)
        if path.exists() and shard_is_complete(path, [Path(f).name for f in chunk], hash_, stage.datasets,
                                               stage.prefix):
            continue
        todo.append((path, chunk, index))
    return todo, count, len(mine)


def run_stage(stage, folders, out, config, runner=RunnerOptions(), seed=0, source=None, log=print):
    """Plan, skip complete shards, run the rest; returns the list of task reports (by shard).

    ``folders``: the outfit folders, sorted by id (``source``: the folder they were listed in,
    recorded); ``config``: the stage's section (an instance of ``stage.config_class``), handed
    to every task as it is. The resolved config is written to ``OUT/<stage>_config.json``.
    """
    if not isinstance(config, stage.config_class):
        raise TypeError(f"run_stage({stage.name}): config must be a {stage.config_class.__name__}")
    section, config = config, config.as_dict()
    if runner.outfits_per_shard < 1:
        raise ConfigError(f"--outfits-per-shard {runner.outfits_per_shard}: must be at least 1")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(out, log)
    hash_ = config_hash(config, seed, runner.outfits_per_shard)
    todo, count, planned = plan_shards(stage, folders, out, hash_, runner)
    write_text(out / resolved_config(stage.name, "json"), json.dumps(
        {"config": config, "seed": seed, "outfits_per_shard": runner.outfits_per_shard, "config_hash": hash_,
         "outfits": str(source), "shards": count}, indent=1))
    log(f"{len(folders)} outfits in {count} shards of {runner.outfits_per_shard}; "
        f"{len(todo)} to write, {planned - len(todo)} complete (skipped)")
    reports = []
    text = json.dumps(config, sort_keys=True)
    # the largest shards first, so that no worker is left with a big one at the end
    tasks = [(Path(path).name, build_shard, (stage, str(path), chunk, section, text, seed, hash_, index, count))
             for path, chunk, index in sorted(todo, key=lambda t: -shard_cost(t[1]))]
    with make_executor(runner.workers, runner.scheduler, runner.local_cluster, threads=runner.threads) as executor, \
            Progress(len(todo), "shards", log, name=stage.name) as progress:
        for _, future in as_finished(executor, tasks, progress):
            report = future.result()
            reports.append(report)
            line = (f"[{progress.done + 1}/{len(todo)}] {Path(report['shard']).name}: {report['outfits']} outfits, "
                    f"{report['seconds']:.1f} s")
            for outfit_id, error in report["failed"].items():
                line += f"\n  outfit {outfit_id} failed: {error}"
            progress.advance(line=line)
    failed = sum(len(r["failed"]) for r in reports)
    if failed:
        log(f"{failed} outfits failed; their shards are incomplete and a rerun redoes them")
    return sorted(reports, key=lambda r: r["shard"])
