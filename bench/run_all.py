"""One command, one run: every benchmark, then the headline figures with their baseline ratios.

    .venv/bin/python bench/run_all.py [--quick]

Builds a small library and a few outfits (anny), then runs bench/combine.py, bench/fields.py,
bench/sample_fields.py, bench/render_views.py, bench/train.py and bench/scaling.py (the
yardstick, the scaling table written to bench/results.md and .png, the projected paper run,
the shard codecs of bench/shard_codecs.py)
one after another on this machine and prints each one's output and, at the end, the lines
that carry the headline figures.
"""

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def run(command, log):
    start = time.perf_counter()
    result = subprocess.run(command, capture_output=True, text=True, cwd=HERE.parent)
    output = "\n".join(line for line in (result.stdout + result.stderr).splitlines()
                       if not line.lstrip().startswith(("Warp", "CUDA", "Devices", '"cpu"', "Kernel", "/root/.cache",
                                                        "Module anny")))
    log(f"$ {' '.join(map(str, command))}  ({time.perf_counter() - start:.0f} s)\n{output}\n")
    if result.returncode:
        raise SystemExit(f"{command[1]} failed with status {result.returncode}")
    return output


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="one outfit per benchmark, fewer steps")
    args = parser.parse_args()
    python = sys.executable
    outputs = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        from lgnprep.garments.build import synth_library
        from lgnprep.outfits.combine import combine

        synth_library(tmp / "lib", seed=3, spacing=0.01, log=lambda m: None, cloth=False)
        (tmp / "rules.yaml").write_text("combinations:\n  - name: shirt_pant_coat\n    layers: [shirt, pant, coat]\n")
        combine(tmp / "lib", tmp / "outfits", poses=["rest"], count=1, seed=0, rules_path=tmp / "rules.yaml",
                log=lambda m: None)
        outfit = sorted((tmp / "outfits").glob("o*/outfit.json"))[0].parent
        outputs["combine"] = run([python, "bench/combine.py", "--count", "1"], print)
        outputs["fields"] = run([python, "bench/fields.py"], print)
        outputs["sample-fields"] = run([python, "bench/sample_fields.py", str(tmp / "outfits")], print)
        outputs["render-views"] = run([python, "bench/render_views.py", str(outfit)], print)
        outputs["train"] = run([python, "bench/train.py", "--steps", "5" if args.quick else "20"], print)
        outputs["scaling"] = run([python, "bench/scaling.py"] + (["--quick"] if args.quick else []), print)
    print("== headline figures (same machine, same run)")
    for stage, text in outputs.items():
        for line in text.splitlines():
            if re.search(r"\d(\.\d+)?x\b", line) or any(key in line for key in ("s, penetration", "it/s", " s for ",
                                                                               " Y ", "Projected", "items/s")):
                print(f"{stage:>14}: {line.strip()}")


if __name__ == "__main__":
    main()
