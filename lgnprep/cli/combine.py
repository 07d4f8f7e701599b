"""``lgnprep combine GARMENTS``: layered outfits on the posed body, corrected and verified."""

import functools
from pathlib import Path

from lgnprep.cli.common import (add_config_flag, add_threads_flag, config_line, log, report, resolve, threads,
                                writes_into)
from lgnprep.config import CombineConfig, override
from lgnprep.names import OUTFITS_DIR
from lgnprep.run.lock import out_lock


def _poses(text):
    return int(text) if text.isdigit() else [p for p in text.split(",") if p]


def register(commands):
    parser = commands.add_parser(
        "combine", help="layered outfits on the posed body, intersections corrected and verified",
        description="Draw valid garment combinations from a library (combination rules), dress the "
        "body in each pose, push every layer outside the layers it covers and verify the penetration.",
    )
    parser.add_argument("garments", type=Path, help="garment library folder (lgnprep garments ...)")
    parser.add_argument("--out", type=Path, default=Path(OUTFITS_DIR), help=f"outfits folder (default {OUTFITS_DIR}/)")
    parser.add_argument("--poses", type=_poses, help="number of poses from the pose library, or a comma list of "
                                                     f"names (default {CombineConfig.poses})")
    parser.add_argument("--count", type=int, help=f"garment combinations, each in every pose "
                                                  f"(default {CombineConfig.count})")
    parser.add_argument("--seed", type=int, help="default: the config's, 0")
    parser.add_argument("--body-params", help="'default', 'random' (per combination) or gender=G,age=A,... (0-1 each)")
    parser.add_argument("--clearance", type=float, help=f"metres (default {CombineConfig.clearance})")
    parser.add_argument("--rules", type=str, help="combination rules YAML (default: the shipped rules)")
    parser.add_argument("--workers", type=int, help="default: the config's, else the machine's cores")
    add_threads_flag(parser)
    parser.add_argument("--max-iterations", type=int, help=f"default {CombineConfig.max_iterations}")
    parser.add_argument("--no-preview", action="store_const", const=False, dest="preview",
                        help="skip the PNG per outfit")
    parser.add_argument("--keep-self-intersections", action="store_const", const=False,
                        dest="reject_self_intersections",
                        help="write outfits whose garments still intersect themselves (rejected by default)")
    parser.add_argument("--posing", choices=("drape", "skin"),
                        help="skin: the paper's path, skinned and corrected (default); drape: each outfit's cloth "
                             "garments then draped on its body in its pose, inside out, and checked (docs/outfits.md)")
    add_config_flag(parser)
    parser.set_defaults(run=run)
    writes_into(parser, "out")


def run(args):
    from lgnprep.names import COMBINE_SUMMARY
    from lgnprep.fields.inspect import outfit_covering
    from lgnprep.outfits.combine import CONFIG_FILE, combine

    config, seed, workers = resolve(args)
    section = override(config.combine, poses=args.poses, count=args.count, body_params=args.body_params,
                       clearance=args.clearance, rules=args.rules, max_iterations=args.max_iterations,
                       preview=args.preview, reject_self_intersections=args.reject_self_intersections,
                       posing=args.posing)
    verify = functools.partial(outfit_covering, config=config.sample_fields)
    with out_lock(args.out, "lgnprep combine", log):
        records = combine(args.garments, args.out, section, seed=seed, workers=workers,
                          threads=threads(args, config), log=log, verify=verify)
    written = sum(r["status"] == "ok" for r in records)
    report(f"{args.garments}/; {config_line(config)}",
           f"{args.out}/ ({written} outfits, {len(records) - written} rejected; {COMBINE_SUMMARY})",
           args.out / CONFIG_FILE)
    return 0
