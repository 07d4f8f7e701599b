"""The yardstick every benchmark divides by, so that machines compare: libigl's fast winding
number of 1,000,000 points on the outfit's outermost garment plus its signed distance of
250,000 points to the body (plain libigl calls, this process's threads).

    .venv/bin/python bench/yardstick.py OUTFIT_FOLDER
"""

import sys
import time

import numpy as np


def yardstick(outfit, repeats=3):
    """Seconds of the yardstick on ``outfit`` (the best of ``repeats``)."""
    import igl

    from lgnprep.outfits.folder import load_outfit

    _, layers = load_outfit(outfit)
    garment, body = layers[-1], layers[0]
    rng = np.random.default_rng(0)
    lo, hi = garment.vertices.min(axis=0), garment.vertices.max(axis=0)
    winding_points = lo + (hi - lo) * rng.random((1_000_000, 3))
    lo, hi = body.vertices.min(axis=0), body.vertices.max(axis=0)
    distance_points = lo + (hi - lo) * rng.random((250_000, 3))
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        igl.fast_winding_number(garment.vertices, garment.faces, winding_points)
        igl.signed_distance(distance_points, body.vertices, body.faces,
                            igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
        best = min(best, time.perf_counter() - start)
    return best


if __name__ == "__main__":
    print(f"yardstick: {yardstick(sys.argv[1]):.2f} s")
