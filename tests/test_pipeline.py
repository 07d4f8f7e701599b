"""The demo pipeline at its smallest setting, the manifest, and the export to the LGN layout."""

import html
import html.parser
import json

import numpy as np
import pytest
import yaml

pytest.importorskip("pyrender", reason="the pipeline renders views")

SMALLEST = {
    "garments": {"count": 1, "spacing": 0.02, "drape": False},  # shells: the drape is tests/garments/test_cloth.py's
    "combine": {"poses": ["t_pose"], "count": 1},
    "sample_fields": {"surface_count": 512, "gif_count": 512, "boundary_count": 64, "remesh_resolution": 48,
                      "gif_resolution": 24},
    "render_views": {"views": 2, "size": 32},
    "data": {"sdf_points": 256, "gif_points": 128, "surface_points": 128, "batch_size": 1, "workers": 0,
             "holdout_combinations": 0},  # one combination: train on it, infer on its front view
    "train": {"checkpoint_every": 10, "phases": [{"name": "masks", "steps": 5}, {"name": "fields", "steps": 10},
                                                 {"name": "cov", "steps": 5}]},
    "infer": {"resolution": 24},
}


@pytest.fixture(scope="module")
def demo(tmp_path_factory, anny_available):
    from lgnprep.pipeline import run_pipeline

    config = yaml.safe_load(open("pipelines/demo.yaml"))
    for key, value in SMALLEST.items():
        config[key] = {**config.get(key, {}), **value}
    config["workers"] = 1
    root = tmp_path_factory.mktemp("demo")
    path = root / "smallest.yaml"
    path.write_text(yaml.safe_dump(config))
    report = run_pipeline(path, root / "out", log=lambda m: None, seeds=(0, 3))  # two training seeds
    return root / "out", report


class _Rows(html.parser.HTMLParser):
    """``{data-key: (data-value, shown text)}`` of the summary table, and every img src."""

    def __init__(self):
        super().__init__()
        self.rows, self.images, self._key, self._text = {}, [], None, []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "tr" and "data-key" in attrs:
            self._key, self._text = attrs["data-key"], []
            self.rows[self._key] = [json.loads(attrs["data-value"]), ""]
        if tag == "img":
            self.images.append(attrs["src"])

    def handle_data(self, data):
        if self._key:
            self._text.append(data)

    def handle_endtag(self, tag):
        if tag == "tr" and self._key:
            self.rows[self._key][1] = " ".join(t.strip() for t in self._text if t.strip())
            self._key = None


def summary_rows(page):
    parser = _Rows()
    parser.feed(page)
    return parser


def test_report_lists_every_stage_with_outputs(demo):
    out, report = demo
    names = [entry["name"] for entry in report]
    assert names == ["garments", "combine", "sample-fields", "render-views", "train", "infer", "eval"]
    page = (out / "report.html").read_text()
    for entry in report:
        assert f'<details id="stage-{entry["name"]}">' in page
        assert entry["files"] and all(p.exists() and p.stat().st_size > 0 for p in entry["files"])
        for picture in entry["pictures"] + entry.get("gallery", []):
            assert picture.exists() and f'src="{picture.relative_to(out)}"' in page
    assert "Chamfer cm" in report[-1]["summary"]
    assert (out / "garments" / "garments_config.yaml").exists()
    assert (out / "shards" / "fields_config.json").exists()
    assert "http" not in page.replace("http-equiv", "")  # nothing fetched: it renders offline


def test_report_summary_holds_the_figures_of_the_stage_outputs(demo):
    """Every figure of the summary table, parsed back from the HTML, against the stage outputs
    read here by other paths (the shards themselves, inspect, metrics.csv, eval.json, verify)."""
    import csv

    import h5py

    from lgnprep.fields.inspect import inspect
    from lgnprep.io.manifest import verify

    out, report = demo
    rows = summary_rows((out / "report.html").read_text()).rows
    value = {key: v for key, (v, _) in rows.items()}
    combine = json.loads((out / "outfits" / "combine_summary.json").read_text())
    written = sorted(p.parent.name for p in (out / "outfits").glob("*/outfit.json"))
    assert value["outfits.planned"] == combine["outfits"] == 1
    assert value["outfits.written"] == len(written) == 1 and value["outfits.rejected"] == 0
    records = [json.loads((out / "outfits" / o / "combine_record.json").read_text()) for o in written]
    pairs = [p for r in records for p in r["pairs"]]
    assert value["penetration.before_m"] == max(p["before"]["penetration_m"] for p in pairs)
    assert value["penetration.after_m"] == max(p["after"]["penetration_m"] for p in pairs)
    assert value["crossings"] == [sum(p["before"]["crossings"] for p in pairs),
                                  sum(p["after"]["crossings"] for p in pairs)]
    folds = [c["self_intersecting_faces"] for r in records for c in r["correction"][1:]]
    assert value["self_intersections"] == [sum(f > 0 for f in folds), sum(folds)]

    shards = sorted((out / "shards").glob("fields-*.h5"))
    near = violations = overlap = 0
    samples, layers = [], []
    for shard in shards:
        summaries, _ = inspect(shard, out / "check_slice.png", log=lambda m: None)
        for s in summaries:
            near += sum(c["near"] for c in s["checks"])
            violations += sum(c["near_violations"] for c in s["checks"])
            overlap += sum(c["overlap"] for c in s["checks"])
        with h5py.File(shard) as handle:
            for group in handle["outfits"].values():
                samples.append(group["sdf/points"].shape[0])
                layers.append(group["sdf/values"].shape[1])
    assert value["fields.shards"] == [len(shards), len(written)]
    assert value["fields.near"] == [near, violations] and near > 0 and violations == 0
    assert value["fields.sdf_samples"] == [min(samples), max(samples)]
    assert value["fields.layers"] == [min(layers), max(layers)]
    assert f"of {overlap}" in rows["fields.fraction"][1]
    assert value[f"shard.{shards[0].name}"]["near"] == near

    with h5py.File(sorted((out / "shards").glob("views-*.h5"))[0]) as handle:
        rgb = next(iter(handle["outfits"].values()))["views/rgb"]
        assert value["views.count"] == rgb.shape[0] == SMALLEST["render_views"]["views"]
        assert value["views.size"] == rgb.shape[1] == rgb.shape[2] == SMALLEST["render_views"]["size"]

    losses = {}
    with open(out / "run" / "metrics.csv") as handle:
        for row in csv.DictReader(handle):
            losses.setdefault(row["phase"], []).append(float(row["loss"]))
    assert set(losses) == {"masks", "fields", "cov"}
    for phase, series in losses.items():  # means over a tenth of the phase at each end (one batch is noisy)
        window = max(1, min(50, len(series) // 10))
        assert value[f"loss.{phase}"] == pytest.approx([np.mean(series[:window]), np.mean(series[-window:])],
                                                       rel=1e-12)
        assert f"first and last {window} of {len(series)} steps)" in rows[f"loss.{phase}"][1]

    evaluation = json.loads((out / "pred" / "eval.json").read_text())
    for layer in evaluation["layers"]:
        assert value[f"eval.{layer['layer']}"] == [layer["p2s_cm"], layer["chamfer_cm"]]
    for pair in evaluation["penetration"]:
        assert value[f"penetration.{pair['pair'][0]}-{pair['pair'][1]}"] == [pair["penetration_cm"],
                                                                              pair["crossings"]]

    for entry in report:
        assert value[f"seconds.{entry['name']}"] == entry["seconds"]
    assert value["seconds.total"] == pytest.approx(sum(e["seconds"] for e in report))
    projection = json.loads((out / "projection.json").read_text())
    assert value["projection.hours"] == projection["hours"] > 0
    per = projection["seconds_per_outfit"]
    assert set(per) == {"combine", "sample-fields", "render-views"} and min(per.values()) > 0
    assert projection["hours"] == pytest.approx(projection["outfits"] * sum(per.values())
                                                / projection["workers"] / 3600)
    assert projection["outfits"] == 1715 * 7  # pipelines/paper.yaml

    checked, problems = verify(out / "data_manifest.yaml")
    assert value["manifest.files"] == checked and problems == []
    assert value["manifest.verify"] == f"lgnprep manifest verify {out / 'data_manifest.yaml'}"


def _chromium():
    import shutil

    return next((shutil.which(name) for name in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(name)), None)


#: Opens every section, then records each image's natural width and the page's width.
CHECK = """<script>
addEventListener('load', () => {
  const height = document.documentElement.scrollHeight;  // as a reader first sees it, sections closed
  document.querySelectorAll('details').forEach(d => d.open = true);
  const images = [...document.images].map(i => [i.getAttribute('src'), i.naturalWidth]);
  const pre = document.createElement('pre');
  pre.id = 'lgnprep-check';
  const sideways = [...document.querySelectorAll('body *')].filter(e => e.scrollWidth > e.clientWidth + 1
      && ['auto', 'scroll'].includes(getComputedStyle(e).overflowX)).map(e => e.tagName + '.' + e.className);
  pre.textContent = JSON.stringify({images, sideways, scroll: document.documentElement.scrollWidth,
                                    window: window.innerWidth, height});
  document.body.appendChild(pre);
});
</script>"""


def test_report_renders_in_headless_chromium(demo, tmp_path):
    """Every <img> loads, nothing is wider than a 1280 px window and nothing in it scrolls
    sideways (all sections open), the page is at most 5,000 px tall as it opens (issue 41; the
    fresh demo's of 2026-12-21: 3,578 px), and a screenshot is written beside the report."""
    import re
    import subprocess

    from PIL import Image

    browser = _chromium()
    if browser is None:
        pytest.skip("no Chromium here: .ci/test-packages installs the Debian package chromium (needs apt-get)")
    out, _ = demo
    page = (out / "report.html").read_text()
    copy = tmp_path / "check.html"  # the page with the check script, reading its pictures from out/
    copy.write_text(page.replace("<head>", f'<head><base href="{out.resolve().as_uri()}/">', 1)
                    .replace("</body>", CHECK + "</body>", 1))
    flags = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--hide-scrollbars",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1280,1000"]
    dom = subprocess.run(flags + ["--virtual-time-budget=20000", "--dump-dom", copy.as_uri()],
                         capture_output=True, text=True, timeout=180)
    found = re.search(r'<pre id="lgnprep-check">(.*?)</pre>', dom.stdout, re.S)
    assert found, dom.stderr[-2000:]
    check = json.loads(html.unescape(found.group(1)))
    sources = summary_rows(page).images
    assert sorted(src for src, _ in check["images"]) == sorted(sources) and len(sources) >= 8
    assert [src for src, width in check["images"] if width == 0] == []
    assert check["scroll"] <= check["window"] == 1280
    assert check["sideways"] == []
    assert 0 < check["height"] <= 5000
    shot = out / "report.png"
    subprocess.run(flags[:-1] + ["--window-size=1280,2600", f"--screenshot={shot}", (out / "report.html").as_uri()],
                   capture_output=True, timeout=180, check=True)
    assert Image.open(shot).size == (1280, 2600)


def test_thumbnails_are_sampled_for_a_paper_sized_run():
    from lgnprep.pipeline import GALLERY, PREVIEWS, sample_evenly

    outfits = [f"o{k:05d}" for k in range(12005)]
    shown = sample_evenly(outfits, PREVIEWS)
    assert len(shown) == PREVIEWS and shown[0] == outfits[0] and shown[-1] == outfits[-1]
    assert len(set(shown)) == PREVIEWS and len(sample_evenly(outfits[:3], GALLERY)) == 3


def test_manifest_verifies_then_catches_a_changed_shard(demo):
    from lgnprep.cli import main
    from lgnprep.io.manifest import load, verify

    out, _ = demo
    data = load(out / "data_manifest.yaml")
    assert data["inputs"]["body"]["model"] == "anny" and "anny_version" in data["inputs"]["body"]
    assert {g["licence"] for g in data["inputs"]["garments"]} and all(len(g["sha256"]) == 64
                                                                      for g in data["inputs"]["garments"])
    assert {"garments", "combine", "sample-fields", "render-views", "train"} <= set(data["outputs"])
    checked, problems = verify(out / "data_manifest.yaml")
    assert checked > 20 and problems == []
    shard = sorted((out / "shards").glob("fields-*.h5"))[0]
    original = shard.read_bytes()
    try:
        shard.write_bytes(original + b"x")  # a size that differs is told before any hashing
        checked, problems = verify(out / "data_manifest.yaml")
        assert problems == [f"sample-fields: {shard} changed ({len(original) + 1:,} bytes, the manifest records "
                            f"{len(original):,}; not hashed)"]
        assert main(["manifest", "verify", str(out / "data_manifest.yaml")]) == 1
        shard.write_bytes(original[:-1] + bytes([original[-1] ^ 1]))  # the same size, one bit flipped
        checked, problems = verify(out / "data_manifest.yaml")  # (the flip may also break its layout)
        assert len(problems) == 1
        assert problems[0].startswith(f"sample-fields: {shard} changed (sha256 differs from the manifest)")
    finally:
        shard.write_bytes(original)


def test_export_of_the_anny_outfit_reads_as_the_official_loader_reads(demo, tmp_path):
    """The official contract (tests/export/contract.py) on a real anny outfit; the export needs
    no torch (run in a process where importing torch fails)."""
    import subprocess
    import sys

    from tests.export.contract import pgn_mask, silhouette_share, walk

    out, _ = demo
    config = tmp_path / "small.yaml"
    config.write_text(yaml.safe_dump({"sample_fields": SMALLEST["sample_fields"], "render_views": {"views": 2}}))
    code = ("import sys; sys.modules['torch'] = None\n"
            "from lgnprep.cli import main\n"
            f"sys.exit(main(['export', {str(out / 'outfits')!r}, '--out', {str(tmp_path / 'lgn')!r}, "
            f"'--config', {str(config)!r}]))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "resolved config:" in result.stdout
    items = walk(tmp_path / "lgn")
    summary = yaml.safe_load((tmp_path / "lgn" / "export_summary.json").read_text())
    assert len(items) == 2 * sum(row["outfits"] for row in summary["combos"].values())
    assert len(items) + 2 * len(summary["unmapped"]) == 2  # one outfit, two views
    for item in items:
        assert min(silhouette_share(item).values()) >= 0.99, item["stem"]
        garments = [g for g in item["labels"] if g != "body"]
        coat = item["stem"].split("_")[3]
        assert pgn_mask(item["pgn"], "coat" if coat else garments[-1]).any()


def test_the_held_out_figures_come_with_their_spread_over_seeds(demo):
    """``lgnprep run --seeds 0,3``: a training, an inference and an evaluation per seed; the
    report's and pred/eval.json's figures are the mean over them, with the spread."""
    import numpy as np

    out, _ = demo
    pooled = json.loads((out / "pred" / "eval.json").read_text())
    second = json.loads((out / "pred-seed3" / "eval.json").read_text())
    assert pooled["seeds"] == [0, 3] and (out / "run-seed3" / "checkpoints" / "last.pt").exists()
    for layer in pooled["layers"]:
        other = next((row for row in second["layers"] if row["layer"] == layer["layer"]), None)
        assert (other is None) == (3 in layer["missing_seeds"])  # a layer seed 3 gave no surface for
        if other is not None:
            assert layer["chamfer_cm_per_seed"][-1] == other["chamfer_cm"]
        values = layer["chamfer_cm_per_seed"]
        assert layer["chamfer_cm"] == pytest.approx(np.mean(values))
        assert layer["chamfer_cm_spread"] == pytest.approx(np.ptp(values))
    rows = summary_rows((out / "report.html").read_text()).rows
    assert rows["eval.seeds"][0] == [0, 3] and "spread" in rows[f"eval.{pooled['layers'][0]['layer']}"][1]
