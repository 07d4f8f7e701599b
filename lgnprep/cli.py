"""``lgnprep``: the data-preparation command line."""

import argparse
import sys
from pathlib import Path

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
    combine = commands.add_parser(
        "combine", help="layered outfits on the posed body, intersections corrected and verified",
        description="Draw valid garment combinations from a library (combination rules), dress the "
        "body in each pose, push every layer outside the layers it covers and verify the penetration.",
    )
    _combine_arguments(combine)
    from lgnprep.fields import inspect as inspect_cli
    from lgnprep.fields import stage

    sample = commands.add_parser(
        "sample-fields", help="ground-truth SDF and GIF samples of every outfit into HDF5 shards",
        description="Per outfit: watertight remesh of each garment, surface/near-surface/uniform SDF "
        "samples of every layer and GIF samples of every garment layer (SPEC.md), in HDF5 shards.",
    )
    stage.add_arguments(sample)
    from lgnprep.render import stage as render_stage

    render = commands.add_parser(
        "render-views", help="the training views of every outfit (pyrender, headless) into HDF5 shards",
        description="Per outfit and view: RGB, front/back normals, segmentation, complete/visible/"
        "indicator masks per layer, depth and the camera; see docs/shards.md.",
    )
    render_stage.add_arguments(render)
    run = commands.add_parser("run", help="the whole chain from one pipeline config, with report.html")
    run.add_argument("pipeline", type=Path, help="e.g. pipelines/demo.yaml")
    run.add_argument("--out", required=True, type=Path)
    run.set_defaults(run=_run)
    manifest = commands.add_parser("manifest", help="data_manifest.yaml: verify checksums")
    manifest.add_argument("action", choices=["verify"])
    manifest.add_argument("path", type=Path, nargs="?", default=Path("data_manifest.yaml"))
    manifest.set_defaults(run=_manifest)
    export = commands.add_parser("export", help="write outfits and shards in another project's layout")
    export.add_argument("outfits", type=Path)
    export.add_argument("shards", type=Path)
    export.add_argument("--format", choices=["lgn"], default="lgn")
    export.add_argument("--out", required=True, type=Path)
    export.set_defaults(run=_export)
    inspect_parser = commands.add_parser("inspect", help="summary, picture and covering check of a shard")
    inspect_cli.add_arguments(inspect_parser)
    return parser


def _run(args):
    from lgnprep.pipeline import run_pipeline

    run_pipeline(args.pipeline, args.out, log=lambda message: print(message, flush=True))
    return 0


def _manifest(args):
    from lgnprep.io.manifest import verify

    checked, problems = verify(args.path)
    for problem in problems:
        print(problem)
    print(f"{args.path}: {checked} files checked, {len(problems)} problems")
    return 1 if problems else 0


def _export(args):
    from lgnprep.export import export_lgn

    count = export_lgn(args.outfits, args.shards, args.out, log=lambda message: print(message, flush=True))
    print(f"exported {count} outfits to {args.out}")
    return 0


def _poses(text):
    return int(text) if text.isdigit() else [p for p in text.split(",") if p]


def _combine_arguments(parser):
    from lgnprep.outfits.combine import CLEARANCE, main

    parser.add_argument("garments", type=Path, help="garment library folder (lgnprep garments ...)")
    parser.add_argument("--out", required=True, type=Path, help="outfits folder")
    parser.add_argument("--poses", type=_poses, default=7,
                        help="number of poses from the pose library, or a comma list of names (default 7)")
    parser.add_argument("--count", type=int, default=10, help="garment combinations (each in every pose)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--body-params", default="default",
                        help="'default', 'random' (per combination) or gender=G,age=A,... (0-1 each)")
    parser.add_argument("--clearance", type=float, default=CLEARANCE, help="metres (default 0.003)")
    parser.add_argument("--rules", type=Path, help="combination rules YAML (default: the shipped rules)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--max-iterations", type=int, default=60)
    parser.add_argument("--no-preview", action="store_true", help="skip the PNG per outfit")
    parser.add_argument("--reject-self-intersections", action="store_true",
                        help="also reject outfits whose correction adds self-intersecting faces to a garment")
    parser.set_defaults(run=main)


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except LgnprepError as error:
        print(f"lgnprep {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
