"""``lgnprep run PIPELINE --out DIR``: every stage from one config, with report.html."""

from pathlib import Path

from lgnprep.cli.common import log, writes_into


def register(commands):
    parser = commands.add_parser("run", help="the whole chain from one pipeline config, with report.html")
    parser.add_argument("pipeline", type=Path, help="e.g. pipelines/demo.yaml")
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--seeds", type=_seeds, default=(),
                        help="training seeds, e.g. 0,1,2: the network trained, inferred and evaluated once per "
                             "seed; report.html and pred/eval.json show the mean and spread (default: the "
                             "config's train.seed)")
    parser.set_defaults(run=run)
    writes_into(parser, "out")


def _seeds(text):
    from lgnprep.errors import ConfigError

    try:
        seeds = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise ConfigError(f"--seeds {text!r}: expected a comma list of whole numbers, e.g. 0,1,2")
    if not seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise ConfigError(f"--seeds {text!r}: expected distinct whole numbers 0 or more")
    return seeds


def run(args):
    from lgnprep.pipeline import run_pipeline

    run_pipeline(args.pipeline, args.out, log=log, seeds=args.seeds)
    return 0
