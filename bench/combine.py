"""Seconds per outfit for ``lgnprep combine`` (3 garment layers, one pose), penetration before
and after, correction iterations; baseline: the same outfit with every vertex pushed out at once
by a uniform inflation of each garment (what the issue rules out), for the displacement ratio.

    .venv/bin/python bench/combine.py [--spacing 0.01] [--pose rest]
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

RULES = "combinations:\n  - name: shirt_pant_coat\n    layers: [shirt, pant, coat]\n"


def time_posing(library, pose):
    """Seconds per garment: ``(skinning, untangling)`` into ``pose`` (posing is per garment, shared
    by every outfit that wears it)."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.library import list_library, load_garment
    from lgnprep.geometry.untangle import untangle
    from lgnprep.outfits.posing import BodyCache, dress_garment

    bodies = BodyCache()
    bodies.get(None, pose), bodies.get(None, "t_pose")
    make_body()
    seconds = {}
    for folder in list_library(library):
        garment = load_garment(folder)
        start = time.perf_counter()
        skinned = dress_garment(garment, None, pose, bodies)
        middle = time.perf_counter()
        untangle(skinned, garment.faces)
        seconds[garment.id] = (middle - start, time.perf_counter() - middle)
    return seconds


def main():
    from lgnprep.garments.build import synth_library
    from lgnprep.outfits.combine import correct_outfit, plan
    from lgnprep.geometry.contact import Surface, penetration

    parser = argparse.ArgumentParser()
    parser.add_argument("--spacing", type=float, default=0.01)
    parser.add_argument("--pose", default="rest")
    parser.add_argument("--count", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        synth_library(tmp / "lib", seed=3, spacing=args.spacing, log=lambda m: None, cloth=False)
        (tmp / "rules.yaml").write_text(RULES)
        posing = time_posing(tmp / "lib", args.pose)
        jobs = plan(tmp / "lib", [args.pose], args.count, 0, rules_path=tmp / "rules.yaml", log=lambda m: None)
        for job in jobs:
            timings = {}
            start = time.perf_counter()
            corrected, record = correct_outfit(job, timings=timings)
            seconds = time.perf_counter() - start
            garments = [layer["name"] for layer in job.layers[1:]]
            steps = {"skinning": sum(posing[g][0] for g in garments),
                     "untangle after posing": sum(posing[g][1] for g in garments), **timings}
            total = sum(steps.values())
            print(f"  steps (s, share of the outfit's {total:.2f} s): "
                  + ", ".join(f"{k} {v:.2f} ({v / total:.0%})" for k, v in steps.items()))
            iterations = [c["iterations"] for c in record["correction"][1:]]
            moved = [c["moved_vertices"] for c in record["correction"][1:]]
            before = max(p["before"]["penetration_m"] for p in record["pairs"])
            after = max(p["after"]["penetration_m"] for p in record["pairs"])
            names = "+".join(layer["name"] for layer in job.layers[1:])
            print(f"{names}: {seconds:.2f} s, penetration {before * 1000:.2f} -> {after * 1000:.3f} mm, "
                  f"iterations per layer {iterations}, vertices moved {moved} of "
                  f"{[len(layer['vertices']) for layer in job.layers[1:]]}, {record['status']}")
            # baseline: inflate each garment uniformly along its vertex normals until no pair penetrates
            start = time.perf_counter()
            layers = [np.array(layer["vertices"]) for layer in job.layers]
            inflation = [0.0]
            for j in range(1, len(layers)):
                import trimesh

                normals = trimesh.Trimesh(layers[j], job.layers[j]["faces"], process=False).vertex_normals
                for amount in (0.0, 0.002, 0.004, 0.008, 0.016, 0.032):
                    trial = layers[j] + amount * normals
                    surf = Surface(trial, job.layers[j]["faces"], closed=False)
                    reports = [penetration(surf, Surface(layers[i], job.layers[i]["faces"], closed=(i == 0)))
                               for (o, i) in job.covers if o == j]
                    if all(r.crossings == 0 and r.penetration_m < 1e-4 for r in reports):
                        break
                else:
                    amount = float("inf")  # no inflation up to 32 mm separates the layers
                layers[j] = trial
                inflation.append(amount)
            base_seconds = time.perf_counter() - start
            ours = max(np.linalg.norm(c - np.array(l["vertices"]), axis=1).mean()
                       for c, l in zip(corrected[1:], job.layers[1:]))
            print(f"  baseline uniform inflation: {base_seconds:.2f} s, inflation per layer "
                  f"{[f'{a * 1000:.0f} mm' for a in inflation[1:]]} (inf: not separated by 32 mm); "
                  f"mean displacement {max(inflation) * 1000:.1f} mm vs ours {ours * 1000:.2f} mm "
                  f"(ratio {max(inflation) / max(ours, 1e-9):.0f}x), time ratio {base_seconds / seconds:.1f}x")


if __name__ == "__main__":
    main()
