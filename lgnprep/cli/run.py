"""``lgnprep run PIPELINE --out DIR``: every stage from one config, with report.html."""

from pathlib import Path

from lgnprep.cli.common import log


def register(commands):
    parser = commands.add_parser("run", help="the whole chain from one pipeline config, with report.html")
    parser.add_argument("pipeline", type=Path, help="e.g. pipelines/demo.yaml")
    parser.add_argument("--out", required=True, type=Path)
    parser.set_defaults(run=run)


def run(args):
    from lgnprep.pipeline import run_pipeline

    run_pipeline(args.pipeline, args.out, log=log)
    return 0
