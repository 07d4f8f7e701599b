"""``report.html`` of a ``lgnprep run``: every stage with its time, outputs, summary and pictures."""

import html
from pathlib import Path

from lgnprep.io.atomic import write_text


def write_report(path, results, root):
    """Write the page for the stage ``results`` of :func:`lgnprep.pipeline.run_pipeline`."""
    rows = []
    for entry in results:
        pictures = "".join(
            f'<figure><img src="{html.escape(str(Path(p).relative_to(root)))}" style="max-width:100%">'
            f"<figcaption>{html.escape(Path(p).name)}</figcaption></figure>"
            for p in entry.get("pictures", []) if Path(p).exists())
        rows.append(
            f"<section><h2>{html.escape(entry['name'])}</h2><p>{entry['seconds']:.1f} s, "
            f"{len(entry.get('files', []))} output files</p><pre>{html.escape(str(entry.get('summary', '')))}</pre>"
            f"{pictures}</section>")
    total = sum(e["seconds"] for e in results)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>lgnprep run</title></head><body>"
            f"<h1>lgnprep run</h1><p>{len(results)} stages, {total:.0f} s in all</p>{''.join(rows)}</body></html>")
    write_text(path, page)
