"""``lgnprep``: the data-preparation command line."""

import argparse
import sys

from lgnprep import __version__
from lgnprep.errors import LgnprepError


def build_parser():
    from lgnprep import fields_cli

    parser = argparse.ArgumentParser(
        prog="lgnprep", description="Training data and ground truth for layered-garment reconstruction."
    )
    parser.add_argument("--version", action="version", version=f"lgnprep {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    fields = commands.add_parser(
        "fields",
        help="watertight remesh and field cross-sections of one open garment",
        description="Winding number, winding occupancy, watertight remesh, SDF and GIF of one "
        "open garment mesh: writes the watertight PLY, a PNG of field cross-sections and a summary.",
    )
    fields_cli.add_arguments(fields)
    fields.set_defaults(run=fields_cli.run)
    from lgnprep.garments import cli as garments_cli

    garments = commands.add_parser("garments", help="garment libraries: synth, import, import-makehuman, show")
    garments_cli.add_arguments(garments)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except LgnprepError as error:
        print(f"lgnprep {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
