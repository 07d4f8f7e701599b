"""``lgnprep inspect SHARD``: what a shard holds, a picture of it, and its checks."""

from pathlib import Path

from lgnprep.cli.common import log
from lgnprep.io.shards import check_shard, shard_stage


def register(commands):
    parser = commands.add_parser("inspect", help="summary, picture and checks of a field or view shard")
    parser.add_argument("shard", type=Path)
    parser.add_argument("--png", type=Path, help="write a picture there (default: none)")
    parser.set_defaults(run=run)


def inspect_shard(shard, png=None, log=log):
    """Checksums of every dataset, then the field or view summary: ``(summaries, failures)``."""
    check_shard(shard)
    if shard_stage(shard) == "views":
        from lgnprep.render.inspect import inspect_views

        return inspect_views(shard, png, log)
    from lgnprep.fields.inspect import inspect

    return inspect(shard, png, log)


def run(args):
    _, failures = inspect_shard(args.shard, args.png)
    return 1 if failures else 0
