"""``report.html`` of a ``lgnprep run``: the run's verdict at a glance.

At the top one table of what decides whether to trust and use the run — outfits planned,
written and rejected, penetration and crossings before and after correction, self-intersecting
layers, the ground-truth checks of every field shard, the views, the training loss per phase,
the evaluation per layer, the seconds per stage and per outfit with the projected cost of the
paper config here, the manifest — each figure read back from the stage's own output file
(``combine_summary.json``, ``fields_checks.json``, ``views_config.json``, ``metrics.csv``,
``eval.json``, ``projection.json``, ``data_manifest.yaml``), with its picture beside it. Below:
a gallery of rendered views and outfit previews (sampled, so a paper-sized run gives the same
page), then one collapsed section per stage.

Every summary row is ``<tr data-key="..." data-value="JSON">``: the raw figure the row shows, so
the page can be read back by a program (the tests do). The page needs no network: its
stylesheet is inline and the pictures are files beside it.
"""

import csv
import html
import json
from pathlib import Path

from lgnprep.io import manifest
from lgnprep.names import (COMBINE_SUMMARY, EVAL, FIELDS_CHECKS, MANIFEST, METRICS, OUTFITS_DIR, PRED_DIR, PROJECTION,
                           RUN_DIR, SHARDS_DIR, resolved_config)
from lgnprep.io.atomic import write_text

STYLE = """
:root { --ink: #1d232a; --muted: #5b6570; --rule: #d9dee3; --ok: #1b7f3b; --bad: #b3261e; --band: #f4f6f8; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--ink);
       margin: 0 auto; padding: 1.2rem 1.5rem 3rem; max-width: 1240px; }
h1 { font-size: 1.5rem; margin: 0 0 .2rem; } h2 { font-size: 1.15rem; margin: 1.8rem 0 .6rem; }
p.lead { color: var(--muted); margin: 0 0 1rem; }
table { border-collapse: collapse; width: 100%; }
table.summary th, table.summary td { border-bottom: 1px solid var(--rule); padding: .3rem .55rem;
       text-align: left; vertical-align: top; }
table.summary tr.group th { background: var(--band); font-size: .8rem; letter-spacing: .04em;
       text-transform: uppercase; color: var(--muted); }
table.summary td.label { width: 30%; color: var(--muted); }
table.summary td.value { font-variant-numeric: tabular-nums; overflow-wrap: anywhere; }
table.summary td.pic { width: 250px; border-left: 1px solid var(--rule); text-align: center; }
td.pic img { max-width: 100%; max-height: 230px; height: auto; }
.ok { color: var(--ok); font-weight: 600; } .bad { color: var(--bad); font-weight: 600; }
code { font-size: .9em; background: var(--band); padding: 0 .25em; border-radius: 3px; overflow-wrap: anywhere; }
.grid { display: grid; grid-template-columns: repeat(auto-fill, minmax(210px, 1fr)); gap: .7rem; }
.grid figure { margin: 0; border: 1px solid var(--rule); border-radius: 4px; padding: .35rem; break-inside: avoid; }
.grid img { width: 100%; height: 170px; object-fit: contain; display: block; }
.grid.wide { grid-template-columns: repeat(auto-fill, minmax(340px, 1fr)); } .grid.wide img { height: auto; }
.grid.gallery { grid-template-columns: repeat(auto-fill, minmax(380px, 1fr)); }
.grid.gallery img { height: auto; }
figcaption { font-size: .78rem; color: var(--muted); overflow-wrap: anywhere; margin-top: .2rem; }
details { border: 1px solid var(--rule); border-radius: 4px; margin: .5rem 0; padding: .4rem .8rem; }
details > summary { cursor: pointer; font-weight: 600; }
details > summary span { font-weight: 400; color: var(--muted); }
pre { white-space: pre-wrap; overflow-wrap: anywhere; font-size: .82rem; background: var(--band);
      padding: .5rem; border-radius: 4px; }
table.shards td, table.shards th { border-bottom: 1px solid var(--rule); padding: .2rem .4rem; font-size: .85rem; }
@media (max-width: 760px) { table.summary td.pic { display: none; } }
@media print { body { max-width: none; padding: 0; font-size: 11pt; } a { color: inherit; text-decoration: none; }
  details { border: none; padding: 0; } table.summary tr { break-inside: avoid; } }
"""

#: Opens the collapsed sections for printing (no network, no libraries).
SCRIPT = ("addEventListener('beforeprint', () => document.querySelectorAll('details')"
          ".forEach(d => d.open = true));")

#: Field shards listed one by one in the summary (all when at most this many; else those failing).
SHARD_ROWS = 8


def _read_json(path):
    path = Path(path)
    return json.loads(path.read_text()) if path.exists() else None


def _mm(metres):
    return f"{metres * 1000:.2f} mm"


class Summary:
    """The summary table: groups of rows, each group with an optional picture beside it."""

    def __init__(self, root):
        self.root = Path(root)
        self.groups = []

    def group(self, title, picture=None):
        self.groups.append({"title": title, "picture": picture, "rows": []})

    def row(self, key, label, value, shown, verdict=None):
        """``value``: the raw figure (JSON), ``shown``: its text; ``verdict``: True (ok) / False (bad)."""
        self.groups[-1]["rows"].append((key, label, value, shown, verdict))

    def missing(self, key, label, why):
        self.row(key, label, None, why)

    def html(self):
        out = ['<table class="summary" id="summary">']
        for g in self.groups:
            if not g["rows"]:
                continue
            out.append(f'<tr class="group"><th colspan="3">{html.escape(g["title"])}</th></tr>')
            for n, (key, label, value, shown, verdict) in enumerate(g["rows"]):
                css = "" if verdict is None else (' class="ok"' if verdict else ' class="bad"')
                cells = (f'<td class="label">{html.escape(label)}</td>'
                         f'<td class="value"><span{css}>{html.escape(shown)}</span></td>')
                if n == 0:
                    cells += f'<td class="pic" rowspan="{len(g["rows"])}">{self._picture(g["picture"])}</td>'
                out.append(f'<tr data-key="{html.escape(key)}" data-value="{html.escape(json.dumps(value))}">'
                           f"{cells}</tr>")
        out.append("</table>")
        return "\n".join(out)

    def _picture(self, path):
        if path is None or not Path(path).exists():
            return ""
        return _thumb_link(path, self.root)


def _relative(path, root):
    return Path(path).resolve().relative_to(Path(root).resolve()).as_posix()


def _thumb_link(path, root, caption=None):
    src = html.escape(_relative(path, root))
    image = f'<a href="{src}"><img src="{src}" alt="{html.escape(Path(path).name)}"></a>'
    return image if caption is None else f"<figure>{image}<figcaption>{html.escape(caption)}</figcaption></figure>"


def _grid(paths, root, caption=lambda p: Path(p).parent.name + "/" + Path(p).name, css="grid"):
    figures = [_thumb_link(p, root, caption(p)) for p in paths if Path(p).exists()]
    return f'<div class="{css}">{"".join(figures)}</div>' if figures else ""


def _combine_rows(table, out, results):
    summary = _read_json(out / OUTFITS_DIR / COMBINE_SUMMARY)
    stage = results.get("combine", {})
    table.group("Outfits (combine)", (stage.get("pictures") or [None])[0])
    if summary is None:
        return table.missing("outfits", "outfits", f"no {COMBINE_SUMMARY}")
    table.row("outfits.planned", "planned", summary["outfits"], f"{summary['outfits']}")
    table.row("outfits.written", "written", summary["written"], f"{summary['written']}",
              summary["written"] > 0)
    why = "; ".join(f"{n} {reason}" for reason, n in sorted(summary["rejected_by_reason"].items()))
    table.row("outfits.rejected", "rejected", summary["rejected"],
              f"{summary['rejected']}" + (f" ({why})" if why else ""))
    # what the written data holds is judged (red when it is in doubt); the rejected outfits'
    # figures are shown apart, plain: they are why those outfits were not written
    written = _pairs_figures(summary.get("pairs_written", summary["pairs"]))
    table.row("penetration.before_m", "written outfits: max penetration before correction", written["before"],
              _mm(written["before"]))
    table.row("penetration.after_m", "written outfits: max penetration after correction", written["after"],
              _mm(written["after"]), written["after"] == 0.0)
    table.row("crossings", "written outfits: crossing faces before → after", written["crossings"],
              f"{written['crossings'][0]} → {written['crossings'][1]}", written["crossings"][1] == 0)
    if "pairs_written" in summary and summary["rejected"]:
        every = _pairs_figures(summary["pairs"])
        table.row("rejected.penetration", "rejected outfits (not written): max penetration after correction, "
                  "crossing faces", [every["after"], every["crossings"][1] - written["crossings"][1]],
                  f"{_mm(every['after'])}, {every['crossings'][1] - written['crossings'][1]} crossing faces "
                  "(why they were rejected; none of it is in the data)")
    folds = summary.get("self_intersections_written")
    if folds is not None:
        table.row("self_intersections", "self-intersecting garment layers written (faces)",
                  [folds["layers"], folds["faces"]], f"{folds['layers']} ({folds['faces']} faces)",
                  folds["layers"] == 0)


def _pairs_figures(pairs):
    pairs = list(pairs.values())
    return {"before": max((p["before_max_m"] for p in pairs), default=0.0),
            "after": max((p["after_max_m"] for p in pairs), default=0.0),
            "crossings": [sum(p["crossings_before"] for p in pairs), sum(p["crossings_after"] for p in pairs)]}


def _fields_rows(table, out, results):
    checks = _read_json(out / SHARDS_DIR / FIELDS_CHECKS)
    stage = results.get("sample-fields", {})
    table.group("Ground truth (sample-fields, inspect)", (stage.get("pictures") or [None])[0])
    if checks is None:
        return table.missing("fields", "field shards", f"no {FIELDS_CHECKS}")
    near = sum(c["near"] for c in checks)
    violations = sum(c["near_violations"] for c in checks)
    overlap = sum(c["overlap"] for c in checks)
    holds = sum(c["holds"] for c in checks)
    table.row("fields.shards", "field shards (outfits)", [len(checks), sum(c["outfits"] for c in checks)],
              f"{len(checks)} ({sum(c['outfits'] for c in checks)} outfits)")
    samples = [min(c["sdf_samples"][0] for c in checks), max(c["sdf_samples"][1] for c in checks)]
    layers = [min(c["layers"][0] for c in checks), max(c["layers"][1] for c in checks)]
    table.row("fields.sdf_samples", "SDF samples per outfit", samples, _span(samples))
    table.row("fields.layers", "layers per outfit", layers, _span(layers))
    table.row("fields.near", "covering relation within 1 mm of the inner surface (violations)", [near, violations],
              f"{violations} violations of {near} samples", violations == 0)
    fraction = holds / overlap if overlap else None
    table.row("fields.fraction", "share of all overlap samples with s_outer < s_inner", fraction,
              "no overlap samples" if fraction is None else f"{fraction * 100:.1f}% of {overlap}")
    shown = checks if len(checks) <= SHARD_ROWS else [c for c in checks if c["near_violations"]]
    for c in shown:
        table.row(f"shard.{c['shard']}", c["shard"], c,
                  f"{c['outfits']} outfits, SDF samples {_span(c['sdf_samples'])}, layers {_span(c['layers'])}, "
                  f"{c['near_violations']}/{c['near']} near violations, "
                  + ("no overlap" if c["fraction"] is None else f"{c['fraction'] * 100:.1f}% overlap holds"),
                  c["near_violations"] == 0)


def _span(pair):
    return f"{pair[0]}" if pair[0] == pair[1] else f"{pair[0]}–{pair[1]}"


def _views_rows(table, out, results):
    config = _read_json(out / SHARDS_DIR / resolved_config("views", "json"))
    stage = results.get("render-views", {})
    table.group("Views (render-views)", (stage.get("gallery") or stage.get("pictures") or [None])[0])
    if config is None:
        return table.missing("views", "views", f"no {resolved_config('views', 'json')}")
    table.row("views.count", "views per outfit", config["config"]["views"], f"{config['config']['views']}")
    size = config["config"]["size"]
    table.row("views.size", "image size", size, f"{size} × {size} px")
    table.row("views.shards", "view shards", config["shards"], f"{config['shards']}")


#: The share of a phase's steps averaged at its start and at its end (at least one step, at most
#: :data:`WINDOW_MAX`): one step's loss is one batch's (two items in the demo), which varies by
#: outfit more than the phase changes it.
WINDOW = 0.1
WINDOW_MAX = 50


def loss_by_phase(path):
    """``{phase: {"first": mean loss, "last": mean loss, "window": steps averaged, "steps": n,
    "cov_first", "cov_last": the same of the covering term}}`` from a ``metrics.csv``: the means
    over the first and the last :data:`WINDOW` of each phase's steps."""
    rows = {}
    with open(path, newline="") as handle:
        for row in csv.DictReader(handle):
            rows.setdefault(row["phase"], []).append(row)
    phases = {}
    for phase, entries in rows.items():
        window = max(1, min(WINDOW_MAX, int(len(entries) * WINDOW)))

        def mean(key, part):
            values = [float(r[key]) for r in part if r.get(key) not in (None, "")]
            return sum(values) / len(values) if values else None

        phases[phase] = {"first": mean("loss", entries[:window]), "last": mean("loss", entries[-window:]),
                         "window": window, "steps": len(entries),
                         "cov_first": mean("l_cov", entries[:window]), "cov_last": mean("l_cov", entries[-window:])}
    return phases


def _train_rows(table, out, results):
    stage = results.get("train", {})
    table.group("Training (lgn train)", (stage.get("pictures") or [None])[0])
    path = out / RUN_DIR / METRICS
    if not path.exists():
        return table.missing("loss", "loss", f"no {METRICS}")
    for phase, entry in loss_by_phase(path).items():
        shown = (f"{entry['first']:.4g} → {entry['last']:.4g} (means of the first and last {entry['window']} of "
                 f"{entry['steps']} steps)")
        if phase == "cov" and entry["cov_first"] is not None:
            shown += (f"; of it the covering term L_cov {entry['cov_first']:.3g} → {entry['cov_last']:.3g} (added "
                      "in this phase, so the total starts above the fields phase's)")
        table.row(f"loss.{phase}", f"loss, phase {phase}: start → end", [entry["first"], entry["last"]], shown,
                  entry["last"] < entry["first"])


def _eval_rows(table, out, results):
    stage = results.get("infer", {})
    table.group("Evaluation (held-out view)", (stage.get("pictures") or [None])[0])
    result = _read_json(out / PRED_DIR / EVAL)
    if result is None:
        return table.missing("eval", "evaluation", f"no {EVAL}")
    table.row("eval.outfit", "outfit", result["outfit"], result["outfit"])
    seeds = result.get("seeds", [])
    if len(seeds) > 1:
        table.row("eval.seeds", "training seeds (figures: mean, spread = max - min)", seeds,
                  ", ".join(map(str, seeds)))
    for layer in result["layers"]:
        shown = f"{layer['p2s_cm']:.2f} cm, {layer['chamfer_cm']:.2f} cm"
        if len(seeds) > 1:
            shown = (f"{layer['p2s_cm']:.2f} cm (spread {layer['p2s_cm_spread']:.2f}), {layer['chamfer_cm']:.2f} cm "
                     f"(spread {layer['chamfer_cm_spread']:.2f})")
            if layer.get("missing_seeds"):
                shown += f"; no surface from seed {', '.join(map(str, layer['missing_seeds']))}"
        table.row(f"eval.{layer['layer']}", f"{layer['layer']}: P2S, Chamfer", [layer["p2s_cm"], layer["chamfer_cm"]],
                  shown)
    for pair in result["penetration"]:
        outer, inner = pair["pair"]
        table.row(f"penetration.{outer}-{inner}", f"{outer} into {inner}: penetration (crossings)",
                  [pair["penetration_cm"], pair["crossings"]],
                  f"{pair['penetration_cm']:.3f} cm ({pair['crossings']} crossing faces)")


def _cost_rows(table, out, results, outfits):
    table.group("Cost")
    total = 0.0
    for name, stage in results.items():
        total += stage["seconds"]
        per = f" ({stage['seconds'] / outfits:.2f} s per outfit)" if outfits and name not in ("garments",) else ""
        table.row(f"seconds.{name}", f"{name}", stage["seconds"], f"{stage['seconds']:.1f} s{per}")
    table.row("seconds.total", "whole run", total,
              f"{total:.1f} s" + (f" ({total / outfits:.2f} s per outfit)" if outfits else ""))
    projection = _read_json(out / PROJECTION)
    if projection is None:
        return
    if "skipped" in projection:
        return table.missing("projection", "projected paper run", projection["skipped"])
    per = projection["seconds_per_outfit"]
    table.row("projection.hours", f"projected {Path(projection['config']).name} here", projection["hours"],
              f"{projection['hours']:,.1f} h for {projection['outfits']:,} outfits "
              f"({sum(per.values()):.1f} s each: " + ", ".join(f"{k} {v:.1f} s" for k, v in per.items())
              + f") on {projection['workers']} workers")
    table.row("projection.model", "how projected", projection["model"], projection["model"])


def _manifest_rows(table, out):
    table.group("Provenance")
    path = out / MANIFEST
    if not path.exists():
        return table.missing("manifest", "manifest", f"no {MANIFEST}")
    hashed = manifest.entries(path)
    inputs = sum(stage.startswith("input ") for stage, _, _ in hashed)
    table.row("manifest.files", "files with a sha256 in data_manifest.yaml", len(hashed),
              f"{len(hashed)} ({len(hashed) - inputs} outputs, {inputs} inputs)")
    command = f"lgnprep manifest verify {path}"
    table.row("manifest.verify", "verify with", command, command)


def write_report(path, results, root, config=None):
    """Write the page for the stage ``results`` of :func:`lgnprep.pipeline.run_pipeline` (their
    names, seconds, pictures and summaries; every figure of the table is read from ``root``)."""
    root = Path(root)
    by_name = {r["name"]: r for r in results}
    combine = _read_json(root / OUTFITS_DIR / COMBINE_SUMMARY) or {}
    outfits = combine.get("written", 0)
    table = Summary(root)
    _combine_rows(table, root, by_name)
    _fields_rows(table, root, by_name)
    _views_rows(table, root, by_name)
    _train_rows(table, root, by_name)
    _eval_rows(table, root, by_name)
    _cost_rows(table, root, by_name, outfits)
    _manifest_rows(table, root)

    gallery = [p for r in results for p in r.get("gallery", [])]
    previews = by_name.get("combine", {}).get("pictures", [])
    sections = []
    for entry in results:
        pictures = list(entry.get("pictures", [])) + list(entry.get("gallery", []))
        sections.append(
            f'<details id="stage-{html.escape(entry["name"])}"><summary>{html.escape(entry["name"])} '
            f'<span>{entry["seconds"]:.1f} s, {len(entry.get("files", []))} output files</span></summary>'
            f'<pre>{html.escape(str(entry.get("summary", "")))}</pre>{_grid(pictures, root)}</details>')
    total = sum(e["seconds"] for e in results)
    title = f"lgnprep run {Path(config).name if config else ''} → {root.name}/"
    page = "\n".join([
        "<!doctype html>", '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{STYLE}</style><script>{SCRIPT}</script></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f'<p class="lead">{len(results)} stages, {total:.0f} s in all; {outfits} outfits. Every figure below is '
        "read from the stage's own output file; pictures open at full size.</p>",
        "<h2>Summary</h2>", table.html(),
        "<h2>Gallery</h2>", '<p class="lead">The front view of sampled outfits at 512 px (image, front normals, '
        "segmentation), then the outfit previews.</p>",
        _grid(gallery, root, lambda p: Path(p).stem, "grid gallery"),
        _grid(previews, root, lambda p: Path(p).parent.name),
        "<h2>Stages</h2>", *sections,
        "</body></html>"])
    write_text(path, page)
