"""``lgnprep garments ...``: make, import and look at garment libraries."""

from pathlib import Path

from lgnprep.categories import CATEGORIES, LENGTHS, SLEEVES, VARIANTS
from lgnprep.cli.common import (add_config_flag, add_threads_flag, config_line, log, report, resolve, threads,
                                writes_into)
from lgnprep.config import GarmentsConfig, override
from lgnprep.errors import ConfigError
from lgnprep.garments.build import CONFIG_FILE
from lgnprep.io.mesh import MAX_FACES, MAX_FACES_CEILING
from lgnprep.names import GARMENTS_DIR
from lgnprep.run.lock import out_lock


def register(commands):
    parser = commands.add_parser("garments", help="garment libraries: synth, import, import-makehuman, show")
    sub = parser.add_subparsers(dest="garments_command", required=True)

    synth = sub.add_parser("synth", help="procedural garments of every category on the anny body")
    synth.add_argument("--out", type=Path, default=Path(GARMENTS_DIR), help=f"library folder (default {GARMENTS_DIR}/)")
    synth.add_argument("--seed", type=int, help="default: the config's, 0")
    synth.add_argument("--count", type=int, help=f"garments per variant ({len(VARIANTS)} variants; "
                                                 f"default {GarmentsConfig.count})")
    synth.add_argument("--spacing", type=float, help=f"grid spacing of the cut in metres "
                                                     f"(default {GarmentsConfig.spacing})")
    synth.add_argument("--edge", type=float, help=f"edge length of the cloth mesh in metres (default {GarmentsConfig.edge})")
    synth.add_argument("--patterns", choices=("shell", "designed"),
                       help="garments drawn by pattern programs from the body's measurements, sewn and draped "
                            "(designed), or cut from the offset shell and laid flat (default: the config's, designed)")
    synth.add_argument("--no-drape", action="store_true",
                       help="write the cut's offset shells, not cloth sewn or cut from patterns and draped")
    synth.add_argument("--workers", type=int,
                       help="garments draped at a time, one process each (default: the config's, else the machine's cores)")
    add_threads_flag(synth)
    add_config_flag(synth)
    synth.set_defaults(run=_synth)
    writes_into(synth, "out")

    imp = sub.add_parser("import", help="clean a real garment mesh and bind it to the body")
    imp.add_argument("mesh", type=Path)
    imp.add_argument("--category", required=True, choices=CATEGORIES)
    imp.add_argument("--sleeve", choices=SLEEVES)
    imp.add_argument("--length", choices=LENGTHS)
    imp.add_argument("--units", choices=["m", "dm", "cm", "mm"])
    imp.add_argument("--body", default="anny", help="anny[:pose=P,gender=G,...] (default: anny)")
    imp.add_argument("--offset", help="dx,dy,dz metres added after unit conversion (then no automatic placement)")
    imp.add_argument("--floor", action="store_true", help="the file's y = 0 is the floor the body stands on "
                                                          "(then no automatic placement)")
    imp.add_argument("--place", choices=["auto", "none"],
                     help="auto: fit it onto the body (the default without --offset or --floor); none: as the file is")
    imp.add_argument("--no-fit", dest="fit", action="store_false",
                     help="keep the garment as placed instead of draping it on the body with the cloth simulator")
    imp.add_argument("--no-repair", dest="repair", action="store_false",
                     help="refuse a mesh that needs repair instead of repairing it")
    imp.add_argument("--expect-loops", type=int, help="boundary loops if not the category's usual count")
    imp.add_argument("--licence", default="unknown")
    imp.add_argument("--max-faces", type=int, default=MAX_FACES,
                     help=f"most faces (and vertices) the mesh may have (default {MAX_FACES:,}, "
                          f"at most {MAX_FACES_CEILING:,})")
    imp.add_argument("--out", type=Path, default=Path(GARMENTS_DIR), help=f"library folder (default {GARMENTS_DIR}/)")
    imp.set_defaults(run=_import)
    writes_into(imp, "out")

    mh = sub.add_parser("import-makehuman", help="MakeHuman clothes (.mhclo + .obj) fitted to anny")
    mh.add_argument("sources", nargs="+", type=Path, help=".mhclo files or folders holding them")
    mh.add_argument("--mapping", type=Path, help="YAML: {clothes name: {piece: {category, sleeve|length}}}")
    mh.add_argument("--out", type=Path, default=Path(GARMENTS_DIR), help=f"library folder (default {GARMENTS_DIR}/)")
    mh.set_defaults(run=_import_makehuman)
    writes_into(mh, "out")

    show = sub.add_parser("show", help="contact-sheet PNG of a library (front and side)")
    show.add_argument("library", type=Path, nargs="?", default=Path(GARMENTS_DIR))
    show.add_argument("--out", type=Path, help="PNG path (default LIBRARY/library.png)")
    show.set_defaults(run=_show)


def _synth(args):
    from lgnprep.garments.build import synth_library
    from lgnprep.garments.cloth import ClothConfig

    config, seed, workers = resolve(args)
    section = override(config.garments, count=args.count, spacing=args.spacing, edge=args.edge,
                       drape=False if args.no_drape else None, patterns=args.patterns)
    log(f"synthesizing {section.count} garment(s) of each of {len(VARIANTS)} variants into {args.out}"
        + ((", drawn by pattern programs, sewn" if section.patterns == "designed" else ", cut from the shell's patterns")
           + f" and draped ({workers} at a time)" if section.drape else " (offset shells)"))
    with out_lock(args.out, "lgnprep garments synth", log):
        folders = synth_library(args.out, seed, section.count, section.spacing, cloth=ClothConfig.of(section),
                                workers=workers, threads=threads(args, config), log=log)
    report(f"the anny body; {config_line(config)}", f"{args.out}/ ({len(folders)} garments)",
           args.out / CONFIG_FILE)
    return 0


def parse_offset(text):
    parts = text.split(",")
    try:
        offset = [float(x) for x in parts]
    except ValueError:
        offset = []
    if len(offset) != 3:
        raise ConfigError(f"--offset {text!r}: expected dx,dy,dz (three numbers, metres)")
    return offset


def _import(args):
    from lgnprep.garments.build import import_garment

    if not 1 <= args.max_faces <= MAX_FACES_CEILING:
        raise ConfigError(f"--max-faces {args.max_faces}: outside the allowed range [1, {MAX_FACES_CEILING:,}]")
    with out_lock(args.out, "lgnprep garments import", log):
        folder = import_garment(
            args.mesh, args.category, args.out, sleeve=args.sleeve, length=args.length,
            units=args.units, body=args.body, offset=parse_offset(args.offset) if args.offset else None,
            floor=args.floor, expect_loops=args.expect_loops, licence=args.licence, repair=args.repair,
            place=args.place, max_faces=args.max_faces, fit=args.fit, log=log,
        )
    log(f"wrote {folder}")
    return 0


def _import_makehuman(args):
    from lgnprep.garments.build import import_makehuman

    with out_lock(args.out, "lgnprep garments import-makehuman", log):
        folders = import_makehuman(args.sources, args.out, mapping=args.mapping)
    log(f"{len(folders)} garments in {args.out}")
    return 0


def _show(args):
    from lgnprep.garments.show import library_sheet

    out = args.out or args.library / "library.png"
    count = library_sheet(args.library, out)
    log(f"wrote {out} ({count} garments)")
    return 0
