"""Cloth engines on one garment, side by side: seconds per simulated second, settle time,
stretch against the pattern, penetration into the body, self-intersections; and lgnprep's
drape (newton Style3D) per garment of a library, in yardsticks.

    .venv/bin/python bench/drape.py [--category skirt] [--edge 0.02] [--seconds 3] [--library LIB]

The garment: the seeded cut of ``--category`` (seed 3) on the anny body in the making pose,
remeshed to ``--edge``, its waist held for skirts and pants. Engines measured here:
- newton ``SolverStyle3D`` with the flat panels as the rest shape (lgnprep's drape);
- newton ``SolverVBD`` (its cloth takes no 2-D rest shape: the rest shape is the cut itself),
  4 and 10 substeps a frame.
Genesis (PBD) and MuJoCo (flex) are not installed by lgnprep; docs/garments.md quotes what was
measured of them on this kind of machine.
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np


def cut(category, variant, edge):
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.build import synthesize_garment
    from lgnprep.garments.cloth import remesh, waist_loop
    from lgnprep.garments.pattern import flatten, panel_labels
    from lgnprep.garments.synth import MAKING_POSE, BodyDistance, Landmarks

    body = make_body(pose=MAKING_POSE)
    distance = BodyDistance(body, spacing=0.01)
    _, vertices, faces, _ = synthesize_garment(body, distance, category, variant, 3, category, cloth=True)
    vertices, faces = remesh(vertices, faces, edge)
    pattern = flatten(vertices, faces, panel_labels(vertices, faces, category, Landmarks.from_body(body)))
    pinned = waist_loop(vertices, faces) if category in ("skirt", "pant") else np.zeros(0, np.int64)
    return body, vertices, faces, pattern, pinned


def measures(body, vertices, faces, pattern, draped, seconds, simulated, settle_time):
    from lgnprep.garments.pattern import stretch_summary
    from lgnprep.geometry import signed_distance
    from lgnprep.geometry.triangles import self_intersecting_faces

    depth = signed_distance(body.vertices, body.faces, draped)
    stretch = stretch_summary(draped, faces, pattern)
    return {"vertices": len(vertices), "wall_s": round(seconds, 1), "simulated_s": round(simulated, 2),
            "cpu_s_per_simulated_s": round(seconds / max(simulated, 1e-9), 1),
            "settled_after_s": None if settle_time is None else round(settle_time, 2),
            "stretch_median": round(stretch["median"], 4), "stretch_p95": round(stretch["p95"], 4),
            "penetration_cm": round(max(0.0, -depth.min()) * 100, 2), "inside_vertices": int((depth < 0).sum()),
            "self_intersecting_faces": int(self_intersecting_faces(draped, faces))}


def style3d(body, vertices, faces, pattern, pinned, seconds):
    from lgnprep.garments.drape import DrapeSettings, simulate

    settings = DrapeSettings(max_seconds=seconds)
    start = time.perf_counter()
    draped, report = simulate(vertices, faces, pattern, pinned, body.vertices, body.faces, settings)
    wall = time.perf_counter() - start - report["setup_seconds"]
    return measures(body, vertices, faces, pattern, draped, wall, report["simulated_seconds"],
                    report["simulated_seconds"] if report["settled"] else None)


def vbd(body, vertices, faces, pattern, pinned, seconds, substeps):
    from lgnprep.garments.engine import import_engine

    wp, newton, _ = import_engine()
    builder = newton.ModelBuilder(up_axis=newton.Axis.Y)
    builder.add_cloth_mesh(pos=wp.vec3(0.0, 0.0, 0.0), rot=wp.quat_identity(), scale=1.0, vel=wp.vec3(0.0, 0.0, 0.0),
                           vertices=vertices.tolist(), indices=faces.reshape(-1).tolist(), density=0.2,
                           tri_ke=1e3, tri_ka=1e3, tri_kd=1e-1, edge_ke=1e-3, particle_radius=0.004)
    builder.add_shape_mesh(body=-1, mesh=newton.Mesh(body.vertices.astype(np.float32),
                                                     body.faces.astype(np.int32).reshape(-1)))
    builder.color(include_bending=True)
    model = builder.finalize(device="cpu")
    if len(pinned):
        flags = model.particle_flags.numpy()
        flags[pinned] &= ~newton.ParticleFlags.ACTIVE
        model.particle_flags = wp.array(flags, device="cpu")
    model.soft_contact_ke, model.soft_contact_kd, model.soft_contact_mu = 1e2, 1e-2, 0.2
    model.set_gravity((0.0, -9.81, 0.0))
    solver = newton.solvers.SolverVBD(model=model, iterations=10, particle_enable_self_contact=True,
                                      particle_self_contact_margin=0.01, particle_self_contact_gap=0.004)
    state, scratch, control = model.state(), model.state(), model.control()
    pipeline = newton.CollisionPipeline(model)
    contacts = pipeline.contacts()
    dt = 1.0 / 60 / substeps
    start, frames, settle = time.perf_counter(), 0, None
    while frames < seconds * 60:
        pipeline.collide(state, contacts)
        for _ in range(substeps):
            state.clear_forces()
            solver.step(state, scratch, control, contacts, dt)
            state, scratch = scratch, state
        frames += 1
        speed = np.linalg.norm(state.particle_qd.numpy(), axis=1)
        if frames >= 30 and settle is None and np.mean(speed < 0.02) >= 0.985:
            settle = frames / 60
            break
    wall = time.perf_counter() - start
    return measures(body, vertices, faces, pattern, state.particle_q.numpy().astype(np.float64), wall, frames / 60,
                    settle)


def library_line(library):
    """Seconds per garment of a library's drapes (garment.yaml), in yardsticks of this machine."""
    from lgnprep.garments.library import list_library, load_garment

    sys_path_yardstick = Path(__file__).resolve().parent
    import sys

    sys.path.insert(0, str(sys_path_yardstick))
    from yardstick import yardstick

    garments = [load_garment(f) for f in list_library(library)]
    seconds = [g.meta["cloth"]["drape"]["wall_seconds"] for g in garments if g.meta.get("cloth")]
    with tempfile.TemporaryDirectory() as tmp:
        from lgnprep.body.anny_body import make_body
        from lgnprep.io.mesh import write_ply

        body = make_body(garments[0].meta["body"]["phenotype"], garments[0].meta["body"]["pose"])
        folder = Path(tmp) / "o0000_rest"
        folder.mkdir()
        write_ply(folder / "layer_00_body.ply", body.vertices, body.faces)
        write_ply(folder / "layer_01_skirt.ply", garments[-1].vertices, garments[-1].faces)
        (folder / "outfit.json").write_text(json.dumps({"id": "o0000_rest", "pose": "rest", "covers": [[1, 0]], "layers": [
            {"category": "body", "mesh": "layer_00_body.ply"}, {"category": "skirt", "mesh": "layer_01_skirt.ply"}]}))
        unit = yardstick(folder)
    return {"garments": len(seconds), "seconds_per_garment": round(float(np.mean(seconds)), 1),
            "yardstick_s": round(unit, 2), "yardsticks_per_garment": round(float(np.mean(seconds)) / unit, 1)}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--category", default="skirt")
    parser.add_argument("--variant", default=None)
    parser.add_argument("--edge", type=float, default=0.02)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--library", type=Path, help="also: seconds per garment of this library's drapes")
    args = parser.parse_args()
    body, vertices, faces, pattern, pinned = cut(args.category, args.variant, args.edge)
    rows = {"newton Style3D (panels as rest shape)": style3d(body, vertices, faces, pattern, pinned, args.seconds)}
    for substeps in (4, 10):
        rows[f"newton VBD, {substeps} substeps (rest: the cut)"] = vbd(body, vertices, faces, pattern, pinned,
                                                                        args.seconds, substeps)
    for name, row in rows.items():
        print(f"{name}: {json.dumps(row)}")
    if args.library:
        print(f"library drapes: {json.dumps(library_line(args.library))}")


if __name__ == "__main__":
    main()
