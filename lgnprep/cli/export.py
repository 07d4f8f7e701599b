"""``lgnprep export --format lgn [OUTFITS] [SHARDS] --out DIR``: another project's layout."""

from pathlib import Path

from lgnprep.cli.common import log
from lgnprep.config import OUTFITS_DIR, SHARDS_DIR


def register(commands):
    parser = commands.add_parser("export", help="write outfits and shards in another project's layout")
    parser.add_argument("outfits", type=Path, nargs="?", default=Path(OUTFITS_DIR))
    parser.add_argument("shards", type=Path, nargs="?", default=Path(SHARDS_DIR))
    parser.add_argument("--format", choices=["lgn"], default="lgn")
    parser.add_argument("--out", required=True, type=Path)
    parser.set_defaults(run=run)


def run(args):
    from lgnprep.export import export_lgn

    count = export_lgn(args.outfits, args.shards, args.out, log=log)
    log(f"exported {count} outfits to {args.out}")
    return 0
