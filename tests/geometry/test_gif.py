import numpy as np
import pytest

from lgnprep.geometry import gif, open_region

# Roots of W (W - 0.75) = 0.01: the GIF switches exactly there.
LOW, HIGH = np.sort(np.roots([1.0, -0.75, -0.01]))


def test_roots_are_where_spec_says():
    assert LOW == pytest.approx(-0.013104, abs=1e-6)
    assert HIGH == pytest.approx(0.763104, abs=1e-6)


@pytest.mark.parametrize(
    "w, expected",
    [
        (-1.0, 1), (LOW - 1e-6, 1), (LOW + 1e-6, 0),  # far outside the cloth: GIF 1
        (0.0, 0), (0.5, 0), (0.75, 0),  # around W = 0, across openings, at w_h
        (HIGH - 1e-6, 0), (HIGH + 1e-6, 1), (1.0, 1), (1.5, 1),  # inside
    ],
)
def test_truth_table(w, expected):
    assert gif(np.array([w]))[0] == expected


def test_matches_formula_and_dtype():
    w = np.linspace(-0.5, 1.5, 20001)
    value = (np.sign(w * (w - 0.75) - 0.01) + 1) * 0.5
    g = gif(w)
    assert g.dtype == np.uint8
    defined = value != 0.5
    assert np.array_equal(g[defined], value[defined].astype(np.uint8))


def test_tie_maps_to_zero():
    # delta = 0 puts the tie at W = 0 exactly, where the formula's sign is 0.
    assert gif(np.array([0.0, 0.75]), delta=0.0).tolist() == [0, 0]


def test_other_constants():
    assert gif(np.array([0.65]), w_h=0.6, delta=0.01)[0] == 1
    assert open_region(np.array([0.5]), w_h=0.6)[0] == pytest.approx(-0.05)
    with pytest.raises(ValueError, match=r"w_h must lie in \(0.5, 1\)"):
        open_region(np.array([0.5]), w_h=0.4)


@pytest.mark.parametrize("spacing", [0.02, 0.03], ids=["fine", "coarse"])
def test_refined_gif_level_set_is_the_dense_grids_mesh(spacing):
    from lgnprep.geometry.garment import GarmentField
    from lgnprep.geometry.gif import gif_level_set
    from lgnprep.geometry.shapes import demo_tshirt

    field = GarmentField(*demo_tshirt(spacing=spacing))
    bounds = (field.vertices.min(axis=0) - 0.2, field.vertices.max(axis=0) + 0.2)
    dense = gif_level_set(field.winding, bounds, 64)
    refined = gif_level_set(field.winding, bounds, 64, mesh=(field.vertices, field.faces))
    assert len(dense[1]) > 1000
    assert np.array_equal(dense[0], refined[0]) and np.array_equal(dense[1], refined[1])
