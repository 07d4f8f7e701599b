"""``lgnprep sample-fields``: outfits -> HDF5 field shards, resumable, on any executor.

The CLI plans shards (``--outfits-per-shard`` outfits each, in sorted id order), skips shards
that are complete for this config, and hands the rest to an executor, one task per shard: the
task samples its outfits one after another and writes the shard file itself (one writer per
file, temporary name, renamed when complete). A failing outfit is reported by id with its error
and left out; its shard records the failure and is redone by the next run.
"""

import hashlib
import json
import math
import sys
import time
from concurrent.futures import as_completed
from pathlib import Path

from lgnprep.errors import LgnprepError


def config_hash(config, seed, outfits_per_shard):
    text = json.dumps({"config": config, "seed": seed, "outfits_per_shard": outfits_per_shard}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def list_outfits(root):
    from lgnprep.io.atomic import list_folders

    return list_folders(root, "outfit.json", "outfit")


def parse_shard(text):
    try:
        index, count = (int(x) for x in text.split("/"))
        assert 0 <= index < count
    except (ValueError, AssertionError):
        raise LgnprepError(f"--shard {text!r}: expected i/n with 0 <= i < n")
    return index, count


class Kind:
    """One stage that writes shards: its config class, per-outfit function and datasets."""

    def __init__(self, name):
        self.name = name
        if name == "fields":
            from lgnprep.fields.sample import SampleConfig, sample_outfit
            from lgnprep.fields.shards import DATASETS

            self.config_class, self.work, self.datasets, self.prefix = SampleConfig, sample_outfit, DATASETS, ""
        elif name == "views":
            from lgnprep.render.views import DATASETS, RenderConfig, render_outfit

            self.config_class, self.work, self.datasets, self.prefix = RenderConfig, render_outfit, DATASETS, "views/"
        else:
            raise ValueError(name)


def build_shard(kind, path, folders, config, seed, hash_, index, count):
    """Task: process every outfit of one shard and write it. Returns a report dict."""
    from lgnprep.fields.shards import root_attributes, write_shard
    from lgnprep.garments.build import derive_seed

    kind = Kind(kind)
    start = time.perf_counter()
    results, failed, timings = [], {}, {}
    cfg = kind.config_class.from_dict(config)
    for folder in folders:
        outfit_id = Path(folder).name
        outfit_seed = derive_seed(seed, f"{kind.name}-{outfit_id}")
        try:
            result = kind.work(folder, cfg, outfit_seed, timings)
        except Exception as error:  # noqa: BLE001 - reported by id, the others go on
            failed[outfit_id] = f"{type(error).__name__}: {error}"
            continue
        result["seed"] = outfit_seed
        results.append(result)
    extra = {"config": json.dumps(config, sort_keys=True), "seed": seed,
             "failed": json.dumps(failed), "complete_outfits": len(results)}
    attrs = root_attributes(hash_, count, index, extra)
    write_shard(path, results, attrs, datasets=kind.datasets, prefix=kind.prefix)
    return {"shard": str(path), "outfits": len(results), "failed": failed,
            "seconds": time.perf_counter() - start, "timings": timings}


def shard_ok(kind, path, folders, hash_):
    import h5py

    from lgnprep.fields.shards import shard_is_complete

    kind = Kind(kind)
    if not shard_is_complete(path, [Path(f).name for f in folders], hash_, kind.datasets, kind.prefix):
        return False
    with h5py.File(path, "r") as handle:
        return json.loads(handle.attrs.get("failed", "{}")) == {}


def sample_fields(outfits, out, seed=0, config=None, workers=1, scheduler=None, local_cluster=False,
                  shard=None, outfits_per_shard=16, log=print):
    """``lgnprep sample-fields``: see :func:`run_stage`."""
    return run_stage("fields", outfits, out, seed, config, workers, scheduler, local_cluster, shard,
                     outfits_per_shard, log)


def run_stage(kind, outfits, out, seed=0, config=None, workers=1, scheduler=None, local_cluster=False,
              shard=None, outfits_per_shard=16, log=print):
    """Plan, skip complete shards, run the rest; returns the list of task reports."""
    from lgnprep.fields.shards import shard_name
    from lgnprep.run.executors import make_executor

    config = Kind(kind).config_class.from_dict(config or {}).as_dict()
    if outfits_per_shard < 1:
        raise LgnprepError(f"--outfits-per-shard {outfits_per_shard}: must be at least 1")
    folders = list_outfits(outfits)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    hash_ = config_hash(config, seed, outfits_per_shard)
    count = math.ceil(len(folders) / outfits_per_shard)
    (out / f"{kind}_config.json").write_text(json.dumps(
        {"config": config, "seed": seed, "outfits_per_shard": outfits_per_shard, "config_hash": hash_,
         "outfits": str(outfits), "shards": count}, indent=1))
    mine = range(count) if shard is None else range(shard[0], count, shard[1])
    todo = []
    for index in mine:
        chunk = [str(f) for f in folders[index * outfits_per_shard:(index + 1) * outfits_per_shard]]
        path = out / shard_name(index, count, prefix=kind)
        if path.exists() and shard_ok(kind, path, chunk, hash_):
            continue
        todo.append((path, chunk, index))
    skipped = len(mine) - len(todo)
    log(f"{len(folders)} outfits in {count} shards of {outfits_per_shard}; "
        f"{len(todo)} to write, {skipped} complete (skipped)")
    reports = []
    progress = sys.stderr.isatty()
    with make_executor(workers, scheduler, local_cluster) as executor:
        futures = [executor.submit(build_shard, kind, str(path), chunk, config, seed, hash_, index, count)
                   for path, chunk, index in todo]
        for done, future in enumerate(as_completed(futures), start=1):
            report = future.result()
            reports.append(report)
            line = (f"[{done}/{len(todo)}] {Path(report['shard']).name}: {report['outfits']} outfits, "
                    f"{report['seconds']:.1f} s")
            for outfit_id, error in report["failed"].items():
                line += f"\n  outfit {outfit_id} failed: {error}"
            log(line)
            if progress:
                print(f"\r{done}/{len(todo)} shards", end="", file=sys.stderr, flush=True)
    if progress and todo:
        print(file=sys.stderr)
    failed = sum(len(r["failed"]) for r in reports)
    if failed:
        log(f"{failed} outfits failed; their shards are incomplete and a rerun redoes them")
    return sorted(reports, key=lambda r: r["shard"])


def main(args):
    from lgnprep.fields.sample import SampleConfig

    config = {}
    if args.config:
        import yaml

        data = yaml.safe_load(Path(args.config).read_text()) or {}
        config = data.get("sample_fields", data)
    for key in SampleConfig.__dataclass_fields__:
        value = getattr(args, key, None)
        if value is not None:
            config[key] = value
    reports = sample_fields(args.outfits, args.out, seed=args.seed, config=config, workers=args.workers,
                            scheduler=args.scheduler, local_cluster=args.local_cluster,
                            shard=parse_shard(args.shard) if args.shard else None,
                            outfits_per_shard=args.outfits_per_shard,
                            log=lambda message: print(message, flush=True))
    return 1 if any(r["failed"] for r in reports) else 0


def add_arguments(parser):
    parser.add_argument("outfits", type=Path, help="outfits folder (lgnprep combine)")
    parser.add_argument("--out", required=True, type=Path, help="shards folder")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--config", type=Path, help="YAML with sample_fields: {surface_count: ..., ...}")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    parser.add_argument("--local-cluster", action="store_true", help="start a local Dask cluster")
    parser.add_argument("--shard", help="i/n: only shards with index = i mod n (static partitioning)")
    parser.add_argument("--outfits-per-shard", type=int, default=16)
    for key, kind in (("surface_count", int), ("gif_count", int), ("boundary_count", int),
                      ("remesh_resolution", int), ("gif_resolution", int), ("sigma", float)):
        parser.add_argument(f"--{key.replace('_', '-')}", dest=key, type=kind, help="overrides the config")
    parser.set_defaults(run=main)
