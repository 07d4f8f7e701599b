"""``lgnprep sample-fields [OUTFITS]``: ground-truth SDF and GIF samples into HDF5 shards."""

from lgnprep.cli.common import (add_outfits_to_shards, add_runner_flags, config_line, log, report, resolve,
                                runner_options, shards_written, threads)
from lgnprep.config import SampleFieldsConfig, override
from lgnprep.names import resolved_config

#: Config keys with a flag of their own.
FLAGS = (("surface_count", int), ("gif_count", int), ("boundary_count", int), ("remesh_resolution", int),
         ("gif_resolution", int), ("sigma", float))


def register(commands):
    parser = commands.add_parser(
        "sample-fields", help="ground-truth SDF and GIF samples of every outfit into HDF5 shards",
        description="Per outfit: watertight remesh of each garment, surface/near-surface/uniform SDF "
        "samples of every layer and GIF samples of every garment layer (SPEC.md), in HDF5 shards.",
    )
    add_outfits_to_shards(parser, "shards folder")
    add_runner_flags(parser)
    for key, kind in FLAGS:
        parser.add_argument(f"--{key.replace('_', '-')}", dest=key, type=kind,
                            help=f"overrides the config (default {getattr(SampleFieldsConfig, key)})")
    parser.set_defaults(run=run)


def run(args):
    from lgnprep.fields.stage import FIELDS, sample_fields

    config, seed, workers = resolve(args)
    section = override(config.sample_fields, **{key: getattr(args, key) for key, _ in FLAGS})
    runner = runner_options(args, workers, threads(args, config))
    reports = sample_fields(args.outfits, args.out, section, runner, seed, log=log)
    report(f"{args.outfits}/; {config_line(config)}",
           f"{args.out}/{FIELDS.name}-*.h5 ({shards_written(reports)})",
           args.out / resolved_config(FIELDS.name, "json"))
    return 1 if any(r["failed"] for r in reports) else 0
