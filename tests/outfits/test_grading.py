"""Grading a pattern for another body (issue 39): analytic tubes with exact answers."""

import numpy as np
import pytest

from lgnprep.garments.pattern import edge_stretch, flatten
from lgnprep.geometry.shapes import open_tube
from lgnprep.garments.pattern import stretch_summary
from lgnprep.outfits.layered import grade_pattern, pattern_panels


def _tube_pattern(radius=0.15, height=0.4):
    vertices, faces = open_tube(radius, height, 48, 12)
    panels = (vertices[faces].mean(axis=1)[:, 2] > 0).astype(np.int64)
    return vertices, faces, panels, flatten(vertices, faces, panels)


def test_panels_are_found_from_the_flat_corners_alone():
    _, faces, panels, pattern = _tube_pattern()
    found = pattern_panels(pattern)
    assert found.max() + 1 == 2
    for panel in (0, 1):  # the same partition, whatever the numbering
        assert len(np.unique(found[panels == panel])) == 1
    assert found[panels == 0][0] != found[panels == 1][0]


@pytest.mark.parametrize("girth, rise", [(1.2, 1.1), (0.85, 1.0), (1.0, 0.9)])
def test_a_tube_graded_for_a_wider_and_taller_body_is_cut_wider_and_longer(girth, rise):
    """The tube carried to a body ``girth`` times as round and ``rise`` times as tall: the
    graded panels are that much wider and longer, and the carried tube is at rest on them
    (every edge at its graded length), where on the ungraded pattern it is stretched."""
    vertices, faces, panels, pattern = _tube_pattern()
    moved = vertices * [girth, rise, girth]
    graded = grade_pattern(pattern, faces, vertices, moved)
    ratio = edge_stretch(moved, faces, graded)
    assert np.abs(ratio - 1).max() < 3e-3, np.abs(ratio - 1).max()
    for panel in (0, 1):
        before, after = pattern[panels == panel].reshape(-1, 2), graded[panels == panel].reshape(-1, 2)
        width, height = np.ptp(before, axis=0)
        assert np.ptp(after, axis=0) == pytest.approx([girth * width, rise * height], rel=1e-3)
    ungraded = stretch_summary(moved, faces, pattern)  # the tube on its old pattern: stretched or squeezed
    assert max(ungraded["max"] - 1, 1 - ungraded["p05"]) > 0.09


def test_the_same_body_grades_to_the_same_pattern():
    vertices, faces, _, pattern = _tube_pattern()
    assert np.allclose(grade_pattern(pattern, faces, vertices, vertices), pattern, atol=1e-12)


def test_a_sheared_body_does_not_rotate_the_panels():
    """A symmetric grade: a carried tube that is only wider keeps each panel's grain upright
    (its flat +v still runs up the body)."""
    vertices, faces, _, pattern = _tube_pattern()
    graded = grade_pattern(pattern, faces, vertices, vertices * [1.3, 1.0, 1.3])
    assert np.corrcoef(graded[..., 1].ravel(), vertices[faces][..., 1].ravel())[0, 1] > 0.999
