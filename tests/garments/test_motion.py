"""A body that moves under the cloth (issue 39: outfits draped in their pose): newton's mesh
shape moved and refitted every frame, the cloth carried by contact, held vertices following the
body point under them; and the body's path between two poses."""

import numpy as np
import pytest

pytest.importorskip("newton", reason="the cloth tests need newton (pip install -e '.[test]')")

# the warm-up's drape uses the same cloth and body
from lgnprep.garments.warm import sheet as _sheet, slab as _slab  # noqa: E402


def _drape(body_start, body_end, faces, sheet, pinned, frames):
    from lgnprep.garments.drape import DrapeSettings
    from lgnprep.garments.engine import Cloth, Scene, simulate_scenes

    vertices, cloth_faces, pattern = sheet
    t = np.arange(frames)[:, None, None] / frames
    motion = (1 - t) * body_start + t * body_end if frames else None
    scene = Scene((Cloth(vertices, cloth_faces, pattern, np.asarray(pinned, np.int64)),), body_end, faces, motion)
    (draped,), (report,) = simulate_scenes([scene], DrapeSettings(max_seconds=1.0, min_seconds=0.3))
    return draped[0], report


def test_a_body_that_rises_lifts_the_cloth_lying_on_it_and_a_held_vertex_rides_with_it():
    """A sheet lying on a slab (4 mm above it: the cloth's contact radius); the slab rises 6 cm
    over half a second. The sheet rises with it and ends lying on it again; its held corner
    follows the slab point under it exactly. The same sheet on a slab that stays where the
    moving one ends (the start then 6 cm inside it) is no such drape: nothing held lifts it out
    in time, and the settle waits for the motion (simulated seconds past it)."""
    start, faces = _slab(top=0.0)
    end = start + [0.0, 0.06, 0.0]
    sheet = _sheet(height=0.004)
    corner = [0]
    draped, report = _drape(start, end, faces, sheet, corner, frames=30)
    assert report["body_motion_seconds"] == pytest.approx(0.5)
    assert report["simulated_seconds"] > 0.5  # it settled only after the body stopped
    assert np.allclose(draped[0], sheet[0][0] + [0.0, 0.06, 0.0], atol=1e-6)  # the held corner rode with it
    free = np.delete(draped, 0, axis=0)
    rise = free[:, 1] - 0.004
    assert np.all(rise > 0.05) and np.all(rise < 0.07), (rise.min(), rise.max())  # lifted, lying on the slab
    # a static slab in the end position with the sheet starting inside it: not lifted out the same way
    still, _ = _drape(end, end, faces, sheet, [], frames=0)
    assert np.mean(still[:, 1] > 0.06) < 0.5


def test_the_body_path_between_two_poses_swings_the_limbs_on_arcs():
    """The body moving from the making pose into the walk: its first frame is the making pose's
    body, and along the path a hand keeps its distance from its shoulder joint (bones rotate); a
    path made by blending the two bodies' vertices instead shortens the arm mid-way (the check
    would see it)."""
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.synth import MAKING_POSE
    from lgnprep.outfits.posing import body_motion, smoothstep

    path = body_motion(None, MAKING_POSE, "rest", 8)
    first, last = make_body(None, MAKING_POSE), make_body(None, "rest")
    assert np.array_equal(path[0], first.vertices)
    shoulder = first.bone_labels.index("upperarm01.L")
    hand = int(np.argmax(first.vertices[:, 0]))  # the left hand's tip (+x in the T-pose)
    reach = [np.linalg.norm(frame[hand] - first.bone_heads[shoulder]) for frame in path]
    reach.append(np.linalg.norm(last.vertices[hand] - last.bone_heads[shoulder]))
    assert max(reach) / min(reach) < 1.01, reach
    t = smoothstep(0.5)
    blended = (1 - t) * first.vertices[hand] + t * last.vertices[hand]
    assert np.linalg.norm(blended - first.bone_heads[shoulder]) < 0.95 * min(reach)
    assert smoothstep(0.0) == 0.0 and smoothstep(1.0) == 1.0 and smoothstep(0.5) == 0.5


def test_a_held_waist_is_widened_smoothly_as_far_as_the_correction_pushed_it():
    """A circular waist of 48 vertices; the correction pushed two neighbours out by 1 and 2 cm
    and left the rest. Widened: each moves out at least as far as it was pushed, its neighbours
    follow in a smooth bulge, the far side stays where it was, and an unpushed ring is returned
    as it came."""
    from lgnprep.outfits.combine import widen_ring

    n, window = 48, 3
    angle = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([0.15 * np.cos(angle), np.full(n, 1.0), 0.15 * np.sin(angle)], axis=1)
    corrected = ring.copy()
    corrected[0, [0, 2]] *= (0.15 + 0.01) / 0.15
    corrected[1, [0, 2]] *= (0.15 + 0.02) / 0.15
    widened = widen_ring(ring, corrected, margin=0.0, window=window)
    out = np.linalg.norm(widened[:, [0, 2]], axis=1) - 0.15
    assert out[0] >= 0.01 - 1e-12 and out[1] >= 0.02 - 1e-12
    assert out[n - 1] > 0.005 and out[3] > 0.005  # the bulge spreads along the ring
    reach = 3 * window  # a max and two means over the window either side
    assert np.all(out[2 + reach:n - reach] < 1e-12)  # the far side is untouched
    steps = np.abs(np.diff(np.append(out, out[0])))
    assert steps.max() < 0.01, steps.max()  # no kink of the whole push between neighbours
    assert np.array_equal(widened[:, 1], ring[:, 1])  # only outwards, in the horizontal plane
    assert np.array_equal(widen_ring(ring, ring, margin=0.004), ring)
