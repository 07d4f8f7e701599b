"""``lgn``: the trainer's command line."""

import argparse
import importlib.util
import sys

from lgnprep import __version__


def _info(_args):
    """Report what the trainer would run on."""
    if importlib.util.find_spec("torch") is None:
        print("torch: not installed (pip install 'lgnprep[net]', which pins torch==2.13.0)")
        return 1
    import torch

    print(f"torch {torch.__version__}")
    print(f"cuda available: {torch.cuda.is_available()}")
    if torch.cuda.is_available():
        print(f"device: {torch.cuda.get_device_name(0)}")
    print(f"cpu threads: {torch.get_num_threads()}")
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="lgn", description="Layered-Garment Net trainer.")
    parser.add_argument("--version", action="version", version=f"lgn {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("info", help="torch version and the device training would use").set_defaults(
        run=_info
    )
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
