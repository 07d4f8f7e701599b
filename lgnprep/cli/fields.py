"""``lgnprep fields``: the fields of one open garment mesh, with a picture and a summary."""

import json
import time
from pathlib import Path

import numpy as np
import trimesh

from lgnprep.cli.common import log, writes_into
from lgnprep.errors import LgnprepError
from lgnprep.geometry import GarmentField, mesh_topology
from lgnprep.geometry.shapes import BUILTIN
from lgnprep.io.atomic import write_text
from lgnprep.io.mesh import clean_mesh, load_mesh, write_ply


def register(commands):
    parser = commands.add_parser(
        "fields", help="watertight remesh and field cross-sections of one open garment",
        description="Winding number, winding occupancy, watertight remesh, SDF and GIF of one "
        "open garment mesh: writes the watertight PLY, a PNG of field cross-sections and a summary.",
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("mesh", nargs="?", help="garment mesh (OBJ, PLY, GLB, OFF)")
    source.add_argument("--builtin", choices=sorted(BUILTIN), help="a built-in procedural garment")
    parser.add_argument("--units", choices=["m", "dm", "cm", "mm"], help="units of MESH")
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--resolution", type=int, default=256, help="remesh grid (default 256)")
    parser.add_argument("--exact", action="store_true", help="exact winding numbers (slower)")
    parser.set_defaults(run=run)
    writes_into(parser, "out")


def _load(args):
    if args.builtin:
        vertices, faces = BUILTIN[args.builtin]()
        vertices, faces, _ = clean_mesh(vertices, faces, name=f"builtin:{args.builtin}")
        t = mesh_topology(faces, len(vertices))
        header = [
            f"builtin:{args.builtin}: {t.vertices} vertices, {t.faces} faces, "
            f"{t.boundary_loops} boundary loops, {t.components} component(s), genus {t.genus}"
        ]
        return args.builtin, vertices, faces, header
    loaded = load_mesh(args.mesh, units=args.units)
    _refuse_unfit(args.mesh, loaded.faces, loaded.topology)
    return Path(args.mesh).stem, loaded.vertices, loaded.faces, loaded.summary().splitlines()


def _refuse_unfit(path, faces, topology):
    """Duplicate faces are counted twice by the winding number (W reaches 2, its 0.5 level leaves
    the garment): refused. Non-manifold edges (three or more faces on an edge) are a warning:
    real garments have a few, and a fan of them adds handles to the watertight surface."""
    duplicates = len(faces) - len(np.unique(np.sort(faces, axis=1), axis=0))
    if duplicates:
        raise LgnprepError(f"{path}: {duplicates} duplicate faces (each counted twice by the winding number, so "
                           "its fields mean nothing): repair it first (lgnprep garments import removes them)")
    if topology.non_manifold_edges:
        log(f"warning: {path}: {topology.non_manifold_edges} non-manifold edges (three or more faces on an edge): "
            "the watertight surface may gain handles (see its genus); lgnprep garments import repairs them")


def _summary(name, vertices, faces, closed_v, closed_f, info, timings, outputs):
    cloth = mesh_topology(faces, len(vertices))
    closed = mesh_topology(closed_f, len(closed_v))
    return {
        "garment": name,
        "vertices": cloth.vertices,
        "faces": cloth.faces,
        "boundary_loops": cloth.boundary_loops,
        "non_manifold_edges": cloth.non_manifold_edges,
        "watertight_vertices": closed.vertices,
        "watertight_faces": closed.faces,
        "watertight_components": closed.components,
        "watertight_genus": closed.genus,
        "watertight_volume_m3": float(trimesh.Trimesh(closed_v, closed_f, process=False).volume),
        "grid": list(info.grid.shape),
        "grid_spacing_m": info.grid.spacing,
        "winding_evaluations": info.evaluations,
        "dense_grid_evaluations": info.dense_evaluations,
        "dropped_components_m3": info.dropped_components,
        "seconds": {k: round(v, 3) for k, v in timings.items()},
        "outputs": outputs,
    }


def run(args):
    from lgnprep.viz.fields import fields_figure

    timings = {}
    start = time.perf_counter()
    name, vertices, faces, header = _load(args)
    timings["load"] = time.perf_counter() - start
    log("\n".join(header))
    source = f"builtin:{args.builtin}" if args.builtin else str(args.mesh)
    start = time.perf_counter()
    try:
        field = GarmentField(vertices, faces, resolution=args.resolution, exact=args.exact)
        closed_v, closed_f = field.watertight_mesh
    except LgnprepError as error:  # geometry knows no file names: say which one
        raise type(error)(f"{source}: {error}") from error
    timings["watertight"] = time.perf_counter() - start
    info = field.watertight_info
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    mesh_path = out / f"{name}_watertight.ply"
    write_ply(mesh_path, closed_v, closed_f)
    start = time.perf_counter()
    figure_path = out / f"{name}_fields.png"
    fields_figure(field, figure_path)
    timings["figure"] = time.perf_counter() - start
    summary = _summary(name, vertices, faces, closed_v, closed_f, info, timings, [mesh_path.name, figure_path.name])
    write_text(out / f"{name}_summary.json", json.dumps(summary, indent=2) + "\n")
    log(f"watertight: {summary['watertight_vertices']} vertices, {summary['watertight_faces']} faces, "
        f"{summary['watertight_components']} component(s), genus {summary['watertight_genus']}, "
        f"volume {summary['watertight_volume_m3'] * 1e3:.2f} L")
    log(f"  grid {'x'.join(map(str, info.grid.shape))} at {info.grid.spacing * 1e3:.2f} mm: "
        f"{info.evaluations:,} winding numbers instead of {info.dense_evaluations:,} "
        f"({info.dense_evaluations / max(info.evaluations, 1):.1f}x fewer)")
    log("seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in timings.items()))
    log(f"wrote {mesh_path}, {figure_path}, {out / f'{name}_summary.json'}")
    return 0
