"""``lgnprep garments ...``: make, import and look at garment libraries."""

import sys
from pathlib import Path

from lgnprep.garments.library import CATEGORIES, LENGTHS, SLEEVES


def add_arguments(parser):
    commands = parser.add_subparsers(dest="garments_command", required=True)

    synth = commands.add_parser("synth", help="procedural garments of every category on the anny body")
    synth.add_argument("--out", required=True, type=Path)
    synth.add_argument("--seed", type=int, default=0)
    synth.add_argument("--count", type=int, default=1, help="garments per variant (11 variants)")
    synth.add_argument("--spacing", type=float, default=0.01, help="grid spacing in metres (edge length)")
    synth.set_defaults(run=_synth)

    imp = commands.add_parser("import", help="clean a real garment mesh and bind it to the body")
    imp.add_argument("mesh", type=Path)
    imp.add_argument("--category", required=True, choices=CATEGORIES)
    imp.add_argument("--sleeve", choices=SLEEVES)
    imp.add_argument("--length", choices=LENGTHS)
    imp.add_argument("--units", choices=["m", "dm", "cm", "mm"])
    imp.add_argument("--body", default="anny", help="anny[:pose=P,gender=G,...] (default: anny)")
    imp.add_argument("--offset", default="0,0,0", help="dx,dy,dz metres added after unit conversion")
    imp.add_argument("--floor", action="store_true", help="the file's y = 0 is the floor the body stands on")
    imp.add_argument("--expect-loops", type=int, help="boundary loops if not the category's usual count")
    imp.add_argument("--licence", default="unknown")
    imp.add_argument("--out", required=True, type=Path)
    imp.set_defaults(run=_import)

    mh = commands.add_parser("import-makehuman", help="MakeHuman clothes (.mhclo + .obj) fitted to anny")
    mh.add_argument("sources", nargs="+", type=Path, help=".mhclo files or folders holding them")
    mh.add_argument("--mapping", type=Path, help="YAML: {clothes name: {piece: {category, sleeve|length}}}")
    mh.add_argument("--out", required=True, type=Path)
    mh.set_defaults(run=_import_makehuman)

    show = commands.add_parser("show", help="contact-sheet PNG of a library (front and side)")
    show.add_argument("library", type=Path)
    show.add_argument("--out", type=Path, help="PNG path (default LIBRARY/library.png)")
    show.set_defaults(run=_show)


def _synth(args):
    from lgnprep.garments.build import synth_library

    print(f"synthesizing {args.count} garment(s) of each of 12 variants into {args.out}")
    folders = synth_library(args.out, args.seed, args.count, args.spacing)
    print(f"{len(folders)} garments in {args.out}")
    return 0


def _import(args):
    from lgnprep.errors import LgnprepError
    from lgnprep.garments.build import import_garment

    try:
        offset = [float(x) for x in args.offset.split(",")]
        assert len(offset) == 3
    except (ValueError, AssertionError):
        raise LgnprepError(f"--offset {args.offset!r}: expected dx,dy,dz")
    folder = import_garment(
        args.mesh, args.category, args.out, sleeve=args.sleeve, length=args.length,
        units=args.units, body=args.body, offset=offset, floor=args.floor,
        expect_loops=args.expect_loops, licence=args.licence,
    )
    print(f"wrote {folder}")
    return 0


def _import_makehuman(args):
    from lgnprep.garments.build import import_makehuman

    folders = import_makehuman(args.sources, args.out, mapping=args.mapping)
    print(f"{len(folders)} garments in {args.out}")
    return 0


def _show(args):
    out = args.out or args.library / "library.png"
    count = library_sheet(args.library, out)
    print(f"wrote {out} ({count} garments)", file=sys.stdout)
    return 0


def library_sheet(library, out):
    """Contact-sheet PNG of a library on its bodies (front and side); returns the garment count."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.library import list_library, load_garment
    from lgnprep.viz.meshes import contact_sheet

    items, bodies = [], {}
    for folder in list_library(library):
        garment = load_garment(folder)
        spec = garment.meta["body"]
        key = (tuple(sorted(spec["phenotype"].items())), spec["pose"])
        if key not in bodies:
            bodies[key] = make_body(spec["phenotype"], spec["pose"])
        body = bodies[key]
        variant = garment.meta.get("sleeve") or garment.meta.get("length") or ""
        items.append((
            f"{garment.id}\n{garment.category} {variant}",
            [(body.vertices, body.faces, (0.85, 0.72, 0.62)), (garment.vertices, garment.faces, (0.3, 0.5, 0.85))],
        ))
    contact_sheet(out, items, columns=min(6, len(items)))
    return len(items)
