"""What a paper-sized run (``pipelines/paper.yaml``) would cost on this machine.

Measured, not modelled where it can be: one outfit of a run is sampled and rendered again at the
paper's settings (``sample_fields``, ``render_views``), on one core as the stages run it. The
combination step is timed in the run itself; the paper's garments are made at a finer grid, so
its per-outfit seconds are scaled by the ratio of vertex counts (``(spacing_run /
spacing_paper)^2``: a garment's vertices grow with the square of the inverse spacing), which is
the one modelled factor, and said so. Training is not included (it wants a GPU).
"""

import os
import time

from lgnprep.config import load_config


def measure_outfit(folder, config):
    """Seconds ``{"sample-fields": s, "render-views": s}`` of one outfit at ``config``'s settings."""
    from lgnprep.fields.sample import sample_outfit
    from lgnprep.render.views import render_outfit

    seconds = {}
    start = time.perf_counter()
    sample_outfit(folder, config.sample_fields, seed=0)
    seconds["sample-fields"] = time.perf_counter() - start
    start = time.perf_counter()
    render_outfit(folder, config.render_views, seed=0)
    seconds["render-views"] = time.perf_counter() - start
    return seconds


def project(paper_path, outfit_folder, combine_seconds_per_outfit, run_spacing, cores=None):
    """``{"outfits", "seconds_per_outfit": {stage: s}, "workers", "hours", "model"}`` for the
    paper config at ``paper_path``, from one outfit of this run and its combine timing."""
    paper = load_config(paper_path)
    measured = measure_outfit(outfit_folder, paper)
    scale = (run_spacing / paper.garments.spacing) ** 2
    per_outfit = {"combine": combine_seconds_per_outfit * scale, **measured}
    poses = paper.combine.poses if isinstance(paper.combine.poses, int) else len(paper.combine.poses)
    outfits = paper.combine.count * poses
    workers = max(1, min(paper.workers, cores or os.cpu_count() or 1))
    hours = outfits * sum(per_outfit.values()) / workers / 3600
    return {"outfits": outfits, "seconds_per_outfit": per_outfit, "workers": workers, "hours": hours,
            "model": f"sample-fields and render-views of one outfit timed at the paper's settings here; combine "
                     f"timed in this run and scaled by {scale:.2f} (garment spacing {run_spacing} m here, "
                     f"{paper.garments.spacing} m in the paper config); {workers} workers (the cores here), "
                     "perfect scaling assumed; training not included"}
