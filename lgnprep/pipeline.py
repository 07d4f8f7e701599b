"""``lgnprep run PIPELINE.yaml --out DIR``: the whole chain, one config, one report.

Stages in order — garments (synthesize a library), combine, sample-fields, render-views, train
(the tiny network, the views in ``data.holdout_views`` held out), infer (on the first outfit's
held-out view), eval — each reading its own section of the config (the same sections the
stage commands read with ``--config``). Every stage records its resolved config and hash beside
its outputs and its files in ``DIR/data_manifest.yaml``; ``DIR/report.html`` shows every stage
with its pictures and the metrics. Stages resume like the stand-alone commands.
"""

import hashlib
import html
import json
import time
from pathlib import Path

import yaml

from lgnprep.errors import LgnprepError


def load_pipeline(path):
    path = Path(path)
    if not path.exists():
        raise LgnprepError(f"{path}: no such pipeline config")
    try:
        config = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as error:
        raise LgnprepError(f"{path}: not valid YAML ({error})")
    known = {"seed", "workers", "garments", "combine", "sample_fields", "render_views", "model", "data", "train",
             "infer"}
    unknown = set(config) - known
    if unknown:
        raise LgnprepError(f"{path}: unknown sections {', '.join(sorted(unknown))}")
    return config


def _hash(section):
    return hashlib.sha256(json.dumps(section, sort_keys=True).encode()).hexdigest()[:16]


def _record_config(folder, name, section):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}_stage_config.yaml").write_text(
        yaml.safe_dump({"config": section, "config_hash": _hash(section)}, sort_keys=False))


def run_pipeline(config_path, out, log=print):
    from lgnprep.io import manifest

    config = load_pipeline(config_path)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "pipeline_config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    seed = int(config.get("seed", 0))
    workers = int(config.get("workers", 1))
    manifest_path = out / "data_manifest.yaml"
    report = []

    def stage(name, function):
        log(f"== {name}")
        start = time.perf_counter()
        result = function()
        seconds = time.perf_counter() - start
        result["seconds"] = seconds
        result["name"] = name
        report.append(result)
        manifest.record(manifest_path, name, result.get("files", []), result.get("inputs"))
        log(f"   {name}: {seconds:.1f} s, {len(result.get('files', []))} files")
        return result

    library, outfits, shards, run, pred = (out / k for k in ("garments", "outfits", "shards", "run", "pred"))

    def garments():
        from lgnprep.garments.build import synth_library
        from lgnprep.garments.cli import library_sheet

        section = config.get("garments", {})
        _record_config(library, "garments", section)
        folders = synth_library(library, seed, int(section.get("count", 1)), float(section.get("spacing", 0.01)),
                                log=lambda m: None)
        library_sheet(library, library / "library.png")
        files = [f / name for f in folders for name in ("mesh.ply", "garment.yaml", "skinning.npz")]
        return {"files": files, "pictures": [library / "library.png"],
                "summary": f"{len(folders)} garments",
                "inputs": {"garments": manifest.garment_inputs(library)}}

    def combine():
        from lgnprep.outfits.combine import combine as run_combine

        section = config.get("combine", {})
        _record_config(outfits, "combine", section)
        records = run_combine(library, outfits, poses=section.get("poses", 2), count=int(section.get("count", 3)),
                              seed=seed, body_params=section.get("body_params", "default"),
                              clearance=float(section.get("clearance", 0.003)), rules_path=section.get("rules"),
                              workers=workers, log=lambda m: None)
        written = [r for r in records if r["status"] == "ok"]
        if not written:
            raise LgnprepError("combine wrote no outfit: " + "; ".join(r["reason"] for r in records))
        files = [p for r in written for p in sorted((outfits / r["id"]).iterdir())]
        body = json.loads((outfits / written[0]["id"] / "outfit.json").read_text())["body"]
        from lgnprep.outfits.rules import load_rules

        rules = load_rules(section.get("rules"))
        rules_input = {"path": section.get("rules") or "lgnprep/outfits/rules.yaml (shipped)", "source": rules.source}
        return {"files": files, "pictures": [outfits / r["id"] / "preview.png" for r in written[:6]],
                "summary": f"{len(written)} outfits written, {len(records) - len(written)} rejected",
                "inputs": {"body": body, "rules": rules_input}, "written": [r["id"] for r in written]}

    def fields():
        from lgnprep.fields.inspect import inspect
        from lgnprep.fields.stage import sample_fields

        section = config.get("sample_fields", {})
        reports = sample_fields(outfits, shards, seed=seed, config=section, workers=workers, log=lambda m: None)
        failed = [k for r in reports for k in r["failed"]]
        if failed:
            raise LgnprepError(f"sample-fields failed for {', '.join(failed)}")
        paths = sorted(shards.glob("fields-*.h5"))
        _, problems = inspect(paths[0], shards / "fields_slice.png", log=lambda m: None)
        return {"files": paths, "pictures": [shards / "fields_slice.png"],
                "summary": f"{len(paths)} field shards; covering check: "
                           + ("ok" if not problems else "; ".join(problems))}

    def views():
        from lgnprep.fields.shards import outfit_ids
        from lgnprep.render.stage import contact_sheet, render_views

        section = config.get("render_views", {})
        render_views(outfits, shards, seed=seed, config=section, workers=workers, log=lambda m: None)
        paths = sorted(shards.glob("views-*.h5"))
        first = outfit_ids(paths[0])[0]
        contact_sheet(paths[0], first, shards / "views_sheet.png")
        return {"files": paths, "pictures": [shards / "views_sheet.png"], "summary": f"{len(paths)} view shards"}

    def training():
        from lgnprep.net.train import train

        net_config = {k: config[k] for k in ("model", "data", "train", "infer") if k in config}
        run.mkdir(parents=True, exist_ok=True)
        path = run / "net_config.yaml"
        path.write_text(yaml.safe_dump(net_config, sort_keys=False))
        last = train(shards, path, run, log=lambda m: None)
        return {"files": [last, run / "metrics.csv"], "pictures": [run / "loss.png"],
                "summary": f"checkpoint {last.relative_to(out)}"}

    def inference():
        import numpy as np

        from lgnprep.fields.shards import outfit_ids, read_outfit
        from lgnprep.net.infer import infer, load_model, write_meshes
        from lgnprep.render.views import DATASETS
        from lgnprep.viz.meshes import contact_sheet

        holdout = (config.get("data", {}).get("holdout_views") or [0])[0]
        path = sorted(shards.glob("views-*.h5"))[0]
        outfit_id = outfit_ids(path)[0]
        data = read_outfit(path, outfit_id, DATASETS, "views/")
        meta = json.loads((outfits / outfit_id / "outfit.json").read_text())
        categories = [layer["category"] for layer in meta["layers"]]
        model, _ = load_model(run / "checkpoints" / "last.pt")
        section = config.get("infer", {})
        meshes, _ = infer(model, data["rgb"][holdout], data["segmentation"][holdout],
                          data["calib"][holdout].astype(np.float64), categories,
                          [tuple(p) for p in meta["covers"]], int(section.get("resolution", 64)),
                          float(section.get("epsilon", 1e-3)))
        files = write_meshes(pred, meshes, categories)
        from lgnprep.outfits.combine import CATEGORY_RGB

        shown = [(v, f, CATEGORY_RGB[categories[k]]) for k, (v, f) in meshes.items() if len(f)]
        contact_sheet(pred / "reconstruction.png", [(f"{outfit_id} view {holdout} (held out)", shown)])
        return {"files": files, "pictures": [pred / "reconstruction.png"],
                "summary": f"{outfit_id}, view {holdout}: {len(files)} layers", "outfit": outfit_id}

    def evaluation():
        from lgnprep.net.evaluate import evaluate, format_report

        outfit_id = report[-1]["outfit"]
        result = evaluate(pred, outfits / outfit_id)
        (pred / "eval.json").write_text(json.dumps(result, indent=1))
        return {"files": [pred / "eval.json"], "pictures": [], "summary": format_report(result), "metrics": result}

    for name, function in (("garments", garments), ("combine", combine), ("sample-fields", fields),
                           ("render-views", views), ("train", training), ("infer", inference),
                           ("eval", evaluation)):
        stage(name, function)
    write_report(out / "report.html", report, out)
    log(f"wrote {out / 'report.html'} and {manifest_path}")
    return report


def write_report(path, report, root):
    rows = []
    for entry in report:
        pictures = "".join(
            f'<figure><img src="{html.escape(str(Path(p).relative_to(root)))}" style="max-width:100%">'
            f"<figcaption>{html.escape(Path(p).name)}</figcaption></figure>"
            for p in entry.get("pictures", []) if Path(p).exists())
        rows.append(
            f"<section><h2>{html.escape(entry['name'])}</h2><p>{entry['seconds']:.1f} s, "
            f"{len(entry.get('files', []))} output files</p><pre>{html.escape(str(entry.get('summary', '')))}</pre>"
            f"{pictures}</section>")
    total = sum(e["seconds"] for e in report)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>lgnprep run</title></head><body>"
            f"<h1>lgnprep run</h1><p>{len(report)} stages, {total:.0f} s in all</p>{''.join(rows)}</body></html>")
    Path(path).write_text(page)
