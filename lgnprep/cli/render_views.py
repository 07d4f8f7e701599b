"""``lgnprep render-views [OUTFITS]``: the training views of every outfit into HDF5 shards."""

from pathlib import Path

from lgnprep.cli.common import (add_outfits_to_shards, add_runner_flags, config_line, log, report, resolve,
                                runner_options, shards_written, threads)
from lgnprep.config import RenderViewsConfig, override
from lgnprep.names import resolved_config


def register(commands):
    parser = commands.add_parser(
        "render-views", help="the training views of every outfit (pyrender, headless) into HDF5 shards",
        description="Per outfit and view: RGB, front/back normals, segmentation, complete/visible/"
        "indicator masks per layer, depth and the camera; see docs/shards.md.",
    )
    add_outfits_to_shards(parser, "shards folder, views-*.h5 beside fields-*.h5")
    parser.add_argument("--views", type=int, help=f"views around the vertical axis (default {RenderViewsConfig.views})")
    parser.add_argument("--size", type=int, help=f"image size in pixels (default {RenderViewsConfig.size})")
    parser.add_argument("--png", type=Path, help="also write every image as PNG under this folder")
    add_runner_flags(parser)
    parser.set_defaults(run=run)


def run(args):
    from lgnprep.render.stage import VIEWS, render_views

    config, seed, workers = resolve(args)
    section = override(config.render_views, views=args.views, size=args.size)
    runner = runner_options(args, workers, threads(args, config))
    reports = render_views(args.outfits, args.out, section, runner, seed, png=args.png, log=log)
    report(f"{args.outfits}/; {config_line(config)}",
           f"{args.out}/{VIEWS.name}-*.h5 ({shards_written(reports)})"
           + (f", PNGs under {args.png}" if args.png else ""),
           args.out / resolved_config(VIEWS.name, "json"))
    return 1 if any(r["failed"] for r in reports) else 0
