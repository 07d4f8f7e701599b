"""The command lines: ``lgnprep`` (this module's :func:`main`) and ``lgn``
(:func:`lgnprep.cli.lgn.main`). One module per command; every command ends a user error in one
line naming the file and the cause, exit status 2 (:func:`lgnprep.cli.common.run_command`)."""

import argparse
import sys

from lgnprep import __version__
from lgnprep.cli import combine, export, fields, garments, inspect, manifest, render_views, run, sample_fields
from lgnprep.cli.common import run_command

COMMANDS = (fields, garments, combine, sample_fields, render_views, run, manifest, export, inspect)


def build_parser():
    parser = argparse.ArgumentParser(
        prog="lgnprep", description="Training data and ground truth for layered-garment reconstruction.")
    parser.add_argument("--version", action="version", version=f"lgnprep {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        module.register(commands)
    return parser


def main(argv=None):
    return run_command(build_parser(), argv, "lgnprep")


if __name__ == "__main__":
    sys.exit(main())
