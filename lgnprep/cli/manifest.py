"""``lgnprep manifest verify [MANIFEST]``: re-hash every file a data manifest lists."""

from pathlib import Path

from lgnprep.cli.common import log
from lgnprep.names import MANIFEST


def register(commands):
    parser = commands.add_parser("manifest", help="data_manifest.yaml: verify checksums")
    parser.add_argument("action", choices=["verify"])
    parser.add_argument("path", type=Path, nargs="?", default=Path(MANIFEST))
    parser.set_defaults(run=run)


def run(args):
    from lgnprep.io.manifest import verify

    checked, problems = verify(args.path)
    for problem in problems:
        log(problem)
    log(f"{args.path}: {checked} files checked, {len(problems)} problems")
    return 1 if problems else 0
