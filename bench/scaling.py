"""How the cost grows: seconds and peak memory of ``sample-fields`` on one 4-layer outfit
(body, shirt, pant, coat; paper defaults) against the remesh resolution (128/256/384), the
number of layers (2/3/4) and the sample counts (x1/2, x1, x2); ``render-views`` at the paper's
8 views of 512 px; workers and threads over a few outfits; the training loader's items per
second. Every figure is also given in yardsticks (bench/yardstick.py, measured in the same
run), and the whole table is written to ``bench/results.md`` with a plot ``bench/results.png``.

    .venv/bin/python bench/scaling.py [--outfits 6] [--quick]

Each measurement runs in a fresh process (its peak memory is its own).
"""

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PAPER = {"surface_count": 20480, "gif_count": 20480, "boundary_count": 2048, "remesh_resolution": 256,
         "gif_resolution": 96}


def measure(kind, **arguments):
    """Run one measurement in a fresh process; returns its JSON result."""
    code = (f"import json, sys; sys.path.insert(0, {str(HERE)!r}); from scaling import _child; "
            f"print('RESULT ' + json.dumps(_child({kind!r}, json.loads({json.dumps(arguments)!r}))))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=HERE.parent)
    for line in result.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    raise SystemExit(f"measurement {kind} {arguments} failed:\n{result.stderr[-3000:]}")


def _peak_mb():
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(own, children) / 1024


def _child(kind, arguments):
    """In the measuring process: one timed call."""
    from lgnprep.run.executors import limit_threads

    if arguments.get("threads"):
        limit_threads(arguments["threads"])
    if kind == "yardstick":
        from yardstick import yardstick

        return {"seconds": yardstick(arguments["outfit"])}
    if kind == "sample":
        from lgnprep.config import SampleFieldsConfig
        from lgnprep.fields.sample import sample_outfit

        config = SampleFieldsConfig.from_dict(arguments["config"])
        start = time.perf_counter()
        timings = {}
        sample_outfit(arguments["outfit"], config, seed=0, timings=timings)
        return {"seconds": time.perf_counter() - start, "peak_mb": _peak_mb(), "steps": timings}
    if kind == "render":
        from lgnprep.config import RenderViewsConfig
        from lgnprep.render.views import render_outfit

        config = RenderViewsConfig.from_dict(arguments["config"])
        render_outfit(arguments["outfit"], config, seed=0)  # the GL context and shaders, once
        start = time.perf_counter()
        timings = {}
        render_outfit(arguments["outfit"], config, seed=0, timings=timings)
        return {"seconds": time.perf_counter() - start, "peak_mb": _peak_mb(), "steps": timings}
    if kind == "stage":
        from lgnprep.fields.stage import sample_fields
        from lgnprep.run.stage import RunnerOptions

        start = time.perf_counter()
        sample_fields(arguments["outfits"], arguments["out"], config=arguments["config"],
                      runner=RunnerOptions(workers=arguments["workers"], threads=arguments["threads"],
                                           outfits_per_shard=1), log=lambda message: None)
        return {"seconds": time.perf_counter() - start, "peak_mb": _peak_mb()}
    if kind == "loader":
        import numpy as np

        from lgnprep.config import DataConfig
        from lgnprep.net.data import LayeredDataset

        data = DataConfig()
        dataset = LayeredDataset(arguments["shards"], data.sdf_points, data.gif_points, data.surface_points)
        dataset[0]
        count, start = 0, time.perf_counter()
        for epoch in range(arguments["epochs"]):
            dataset.epoch = epoch
            for item in np.random.default_rng(epoch).permutation(len(dataset)):
                dataset[int(item)]
                count += 1
        return {"items_per_second": count / (time.perf_counter() - start), "items": count, "peak_mb": _peak_mb()}
    if kind == "codecs":
        from shard_codecs import compare

        return {"rows": compare(arguments["shards"])}
    raise ValueError(kind)


def fewer_layers(outfit, keep, target):
    """A copy of ``outfit`` with only its first ``keep`` layers (and the covers among them)."""
    shutil.copytree(outfit, target)
    meta = json.loads((target / "outfit.json").read_text())
    meta["layers"] = meta["layers"][:keep]
    meta["covers"] = [c for c in meta["covers"] if max(c) < keep]
    (target / "outfit.json").write_text(json.dumps(meta, indent=1))
    return target


def make_outfits(root, count):
    from lgnprep.garments.build import synth_library
    from lgnprep.outfits.combine import combine

    synth_library(root / "lib", seed=3, spacing=0.01, log=lambda m: None, cloth=False)
    (root / "rules.yaml").write_text("combinations:\n  - name: shirt_pant_coat\n    layers: [shirt, pant, coat]\n")
    combine(root / "lib", root / "outfits", poses=["rest", "walk"], count=max(1, (count + 1) // 2), seed=0,
            rules_path=root / "rules.yaml", workers=2, log=lambda m: None)
    return sorted(p.parent for p in (root / "outfits").glob("o*/outfit.json"))[:count]


def write_results(rows, yard, path_md, path_png, machine):
    lines = [f"# Scaling (bench/scaling.py, {machine})", "",
             f"Yardstick (bench/yardstick.py) {yard:.2f} s in this run. Times are wall seconds; "
             "peak memory is the measuring process's (and its workers').", "",
             "| measurement | setting | seconds | yardsticks | peak MB |", "|---|---|---:|---:|---:|"]
    for row in rows:
        lines.append(f"| {row['what']} | {row['setting']} | {row['seconds']:.2f} | {row['seconds'] / yard:.2f} | "
                     + (f"{row['peak_mb']:.0f} |" if "peak_mb" in row else "(not measured: read from combine_seconds.json) |"))
    path_md.write_text("\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = {}
    for row in rows:
        groups.setdefault(row["what"], []).append(row)
    fig, axes = plt.subplots(1, len(groups), figsize=(3.2 * len(groups), 3.0), squeeze=False)
    for ax, (what, members) in zip(axes[0], groups.items()):
        ax.bar(range(len(members)), [m["seconds"] / yard for m in members], color="#4c72b0")
        ax.set_xticks(range(len(members)), [m["setting"] for m in members], fontsize=7, rotation=20)
        ax.set_title(what, fontsize=8)
        ax.set_ylabel("yardsticks", fontsize=7)
    fig.suptitle(f"cost against settings ({machine}; yardstick {yard:.2f} s)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path_png, dpi=90)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--outfits", type=int, default=6)
    parser.add_argument("--quick", action="store_true", help="resolutions 128/256 only, one loader epoch")
    parser.add_argument("--out", type=Path, default=HERE / "results.md")
    args = parser.parse_args()
    import platform

    machine = f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores"
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        outfits = make_outfits(tmp, args.outfits)
        outfit = outfits[0]
        yard = measure("yardstick", outfit=str(outfit))["seconds"]
        print(f"yardstick {yard:.2f} s")

        def add(what, setting, result):
            rows.append({"what": what, "setting": setting, **result})
            print(f"{what:<28} {setting:<18} {result['seconds']:7.2f} s  {result['seconds'] / yard:5.2f} Y  "
                  f"{result.get('peak_mb', 0):6.0f} MB", flush=True)

        for resolution in (128, 256) if args.quick else (128, 256, 384):
            add("sample-fields: resolution", f"{resolution}",
                measure("sample", outfit=str(outfit), config=dict(PAPER, remesh_resolution=resolution)))
        for keep in (2, 3, 4):
            folder = outfit if keep == 4 else fewer_layers(outfit, keep, tmp / f"layers{keep}" / outfit.name)
            add("sample-fields: layers", f"{keep}", measure("sample", outfit=str(folder), config=PAPER))
        for factor in (0.5, 1, 2):
            config = {**PAPER, **{k: int(PAPER[k] * factor) for k in ("surface_count", "gif_count", "boundary_count")}}
            add("sample-fields: samples", f"x{factor:g}", measure("sample", outfit=str(outfit), config=config))
        add("render-views", "8 views, 512 px", measure("render", outfit=str(outfit), config={"views": 8, "size": 512}))
        serial = None
        for workers, threads in ((1, 1), (1, 2), (2, 1)):
            result = measure("stage", outfits=str(tmp / "outfits"), out=str(tmp / f"shards-{workers}x{threads}"),
                             config=PAPER, workers=workers, threads=threads)
            result["seconds"] /= len(outfits)
            serial = serial or result["seconds"]
            add("sample-fields per outfit", f"{workers} workers x {threads} threads", result)
            print(f"    speed-up over 1 x 1: {serial / result['seconds']:.2f}x")
        from lgnprep.render.stage import render_views
        from lgnprep.run.stage import RunnerOptions

        shards = tmp / "shards-2x1"
        render_views(tmp / "outfits", shards, config={"views": 8, "size": 512},
                     runner=RunnerOptions(workers=2, outfits_per_shard=1), log=lambda m: None)
        loader = measure("loader", shards=str(shards), epochs=1 if args.quick else 3)
        print(f"loader at paper sizes: {loader['items_per_second']:.1f} items/s ({loader['items']} items)")
        codecs = measure("codecs", shards=str(shards))["rows"]
        from lgnprep.outfits.combine import read_seconds

        combine_seconds = read_seconds(tmp / "outfits")  # work seconds per outfit, one thread each
        combine_per = sum(combine_seconds.values()) / len(combine_seconds)
        add("combine per outfit (3 garments)", "1 thread, 1 cm garments", {"seconds": combine_per})
        yard_end = measure("yardstick", outfit=str(outfit))["seconds"]
        print(f"yardstick again at the end {yard_end:.2f} s (drift {abs(yard_end - yard) / yard * 100:.0f}%)")
    write_results(rows, yard, args.out, args.out.with_suffix(".png"), machine)
    by = {(r["what"], r["setting"]): r["seconds"] for r in rows}
    pool = by[("sample-fields per outfit", "2 workers x 1 threads")]
    one = by[("sample-fields per outfit", "1 workers x 1 threads")]
    efficiency = one / pool / 2
    render = by[("render-views", "8 views, 512 px")]
    # per outfit of a 2-worker run: sample-fields as measured; combine (one thread each) and
    # render-views (one process) shared by the 2 workers at the efficiency sample-fields shows
    chain = pool + (combine_per + render) / (2 * efficiency)
    outfits = 1715 * 7
    lines = [f"\nProjected `pipelines/paper.yaml` ({outfits:,} outfits) on this machine with 2 workers: "
             f"{chain:.2f} s per outfit, {outfits * chain / 3600:.1f} h (2-worker efficiency {efficiency * 100:.0f}%, "
             "training not included). Per added worker, at that efficiency: "
             + ", ".join(f"{w} workers {outfits * chain * 2 / w / 3600:.1f} h" for w in (3, 4, 8, 16)) + ".",
             f"\nTraining loader at paper sizes (8 views of 512 px, 8000/4000/4000 samples): "
             f"{loader['items_per_second']:.1f} items/s in one process.",
             "\nShard codecs (bench/shard_codecs.py; one outfit, reads of one item, chunk cache off):\n",
             "| codec | fields MB | views MB | write s | read ms per item | vs gzip |", "|---|---:|---:|---:|---:|---:|"]
    gzip = next(r for r in codecs if r["codec"] == "gzip")["read_ms"]
    lines += [f"| {r['codec']}{' (used)' if r['codec'] == 'zstd' else ''} | {r['mb_fields']:.2f} | {r['mb_views']:.2f} | "
              f"{r['write_s']:.2f} | {r['read_ms']:.1f} | {gzip / r['read_ms']:.2f}x |" for r in codecs]
    with open(args.out, "a") as handle:
        handle.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {args.out} and {args.out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
