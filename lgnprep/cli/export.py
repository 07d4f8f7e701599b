"""``lgnprep export --format lgn [OUTFITS] --out DIR``: the official LGN code's layout."""

from pathlib import Path

from lgnprep.cli.common import add_config_flag, config_line, log, report, resolve, writes_into
from lgnprep.names import OUTFITS_DIR


def register(commands):
    parser = commands.add_parser(
        "export", help="write outfits in the layout the official LGN code reads (docs/export.md)",
        description="Render every outfit with the official camera, sample its layers in that frame and "
        "write RENDERS/, LABELS/, posed_individual_garments/ and GARMENTS/ as alakhag/lgn's loaders read them.")
    parser.add_argument("outfits", type=Path, nargs="?", default=Path(OUTFITS_DIR),
                        help=f"outfits folder (default {OUTFITS_DIR}/)")
    parser.add_argument("--format", choices=["lgn"], default="lgn")
    parser.add_argument("--out", required=True, type=Path, help="the official code's DATA root")
    parser.add_argument("--seed", type=int, help="default: the config's, 0")
    add_config_flag(parser)
    parser.set_defaults(run=run)
    writes_into(parser, "out")


def run(args):
    from lgnprep.export import CONFIG_FILE, SUMMARY, export_lgn

    config, seed, _ = resolve(args)
    summary = export_lgn(args.outfits, args.out, config.replace(seed=seed), log=log)
    exported = sum(row["outfits"] for row in summary["combos"].values())
    skipped = len(summary["unmapped"]) + len(summary["outside_frame"])
    report(f"{args.outfits}/; {config_line(config)}",
           f"{args.out}/ ({exported} outfits, {sum(r['items'] for r in summary['combos'].values())} items; "
           f"{skipped} outfits not exported, named above; {SUMMARY})", args.out / CONFIG_FILE)
    return 0
