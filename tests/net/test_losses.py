"""Losses, post-processing and trimming on hand-computed inputs."""

import numpy as np
import pytest
import torch

from lgnprep.net import losses
from lgnprep.net.infer import postprocess, trim


def test_sdf_and_gif_losses_by_hand():
    predicted = torch.tensor([[0.1, 0.3], [0.5, 0.0]])  # two layer rows, two points
    target = torch.tensor([[0.0, 0.1], [0.2, 0.4]])
    # mean |diff|: (0.1 + 0.2 + 0.3 + 0.4) / 4
    assert losses.sdf_loss(predicted, target).item() == pytest.approx(0.25)
    h = torch.tensor([[0.9, 0.2]])
    labels = torch.tensor([[1.0, 0.0]])
    assert losses.gif_loss(h, labels, "l1").item() == pytest.approx((0.1 + 0.2) / 2)
    bce = -(np.log(0.9) + np.log(0.8)) / 2
    assert losses.gif_loss(h, labels).item() == pytest.approx(bce, rel=1e-6)


def test_igr_loss_by_hand():
    s = torch.tensor([0.1, -0.2])
    grad = torch.tensor([[0.0, 0.0, 2.0], [1.0, 0.0, 0.0]])
    normals = torch.tensor([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    s_points = torch.tensor([0.0, 0.5])
    # surface: mean |s| = 0.15, mean ||grad - n|| = 0.5; eikonal ((2-1)^2 + 0) / 2 = 0.5;
    # zero term mean exp(-100 |s|) = (1 + exp(-50)) / 2
    value = losses.igr_loss(s, grad, normals, s_points, grad, (1.0, 1.0, 1.0, 0.1))
    assert value.item() == pytest.approx(0.15 + 0.5 + 0.5 + 0.1 * (1 + np.exp(-50)) / 2)


def test_eikonal_term_is_zero_on_exact_sdfs_of_each_layer():
    """Two exact, offset sphere SDFs: each layer's own gradient has unit length (their average,
    which the trainer once took, is no distance field: between the spheres its gradient vanishes)."""
    rng = np.random.default_rng(0)
    centres = torch.tensor([[0.0, 0.0, 0.0], [0.9, 0.0, 0.0]], dtype=torch.float64)
    radii = torch.tensor([0.3, 0.5], dtype=torch.float64)
    points = torch.as_tensor(rng.uniform(-1, 2, (1, 2000, 3))).expand(2, -1, -1)

    def spheres(p):  # (2, P, 3) -> (2, P): row k is sphere k's SDF
        return (p - centres[:, None]).norm(dim=-1) - radii[:, None]

    s, gradient = losses.layer_sdf_and_gradient(spheres, points)
    eikonal = ((gradient.norm(dim=-1) - 1) ** 2).mean()
    assert eikonal.item() < 1e-20
    averaged = points[0].clone().requires_grad_(True)
    (mixed,) = torch.autograd.grad(spheres(averaged.expand(2, -1, -1)).mean(dim=0).sum(), averaged)
    assert mixed.norm(dim=-1).min() < 0.2  # what the eikonal term saw before


def test_covering_loss_by_hand():
    s = torch.tensor([[[0.0, 0.3], [0.0, -0.1]]])  # slot 1 covers slot 0
    h = torch.tensor([[[1.0, 1.0], [1.0, 1.0]]])
    # point 0: s_j - s_i = 0.3 -> 0.3 + 0.2 * 0.09 = 0.318; point 1: -0.1 -> 0 + 0.2 * 0.01 = 0.002
    assert losses.covering_loss(s, h, [[(1, 0)]]).item() == pytest.approx((0.318 + 0.002) / 2)
    # zero where the GIFs do not overlap, whatever the SDFs
    apart = torch.tensor([[[1.0, 0.0], [0.0, 1.0]]])
    assert losses.covering_loss(s, apart, [[(1, 0)]]).item() == 0.0
    # and zero where the relationship holds and the GIFs do not overlap
    holds = torch.tensor([[[0.0, -0.1], [0.2, 0.1]]])
    assert losses.covering_loss(holds, apart, [[(1, 0)]]).item() == 0.0
def test_postprocess_makes_the_cover_smaller_where_both_gifs_are_one():
    rng = np.random.default_rng(0)
    s = rng.normal(size=(1000, 3))
    h = (rng.random((1000, 3)) > 0.3).astype(float)
    h[:, 0] = 1
    covers = [(1, 0), (2, 0), (2, 1)]
    fixed = postprocess(s, h, covers, epsilon=1e-3)
    for j, i in covers:
        both = (h[:, j] > 0.5) & (h[:, i] > 0.5)
        assert (fixed[both, j] <= fixed[both, i] - 1e-3 + 1e-12).all()
        assert np.array_equal(fixed[~both, j] <= s[~both, j], np.ones((~both).sum(), bool))
    untouched = ~((h[:, 1] > 0.5) | (h[:, 2] > 0.5))
    assert np.array_equal(fixed[untouched], s[untouched])
    assert np.array_equal(fixed[:, 0], s[:, 0])  # the innermost layer never moves


def test_sphere_trimmed_by_a_plane_gif_is_an_open_hemisphere():
    from lgnprep.geometry.shapes import sphere
    from lgnprep.geometry.topology import boundary_edges, mesh_topology

    vertices, faces = sphere(0.5, 4)
    vertices, faces = trim(vertices, faces, vertices[:, 2] - 0.1)  # keep z > 0.1
    assert (vertices[:, 2] >= 0.1 - 1e-12).all()
    topology = mesh_topology(faces, len(vertices))
    assert topology.boundary_loops == 1 and topology.is_edge_manifold and topology.components == 1
    edges = boundary_edges(faces)
    rim = vertices[np.unique(edges)]
    assert np.abs(rim[:, 2] - 0.1).max() < 1e-12  # the boundary lies on the plane
    radius = np.sqrt(0.25 - 0.01)
    assert np.abs(np.hypot(rim[:, 0], rim[:, 1]) - radius).max() < 0.01  # chords of the polygon
    area = 0.5 * np.linalg.norm(np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]],
                                         vertices[faces[:, 2]] - vertices[faces[:, 0]]), axis=1).sum()
    assert area == pytest.approx(2 * np.pi * 0.5 * (0.5 - 0.1), rel=0.01)  # cap area 2 pi R h


@pytest.mark.parametrize("layers", [("body", "pant", "shirt", "coat"), ("body", "shirt", "pant", "coat")])
def test_the_covering_order_holds_whichever_way_the_layers_are_listed(layers):
    """The docs' example (pant over a tucked shirt, coat over the shirt): after the
    post-processing every covering pair is at least epsilon apart where both GIFs are 1, with the
    layers listed pant-first or shirt-first (sorting by index left s_pant - s_shirt at 0)."""
    from lgnprep.net.infer import covering_order, parse_covers

    covers = parse_covers("pant>shirt,coat>shirt", list(layers))
    rng = np.random.default_rng(0)
    s = rng.normal(0, 0.01, size=(500, len(layers)))
    h = np.ones_like(s)
    fixed = postprocess(s, h, covers, epsilon=1e-3)
    for j, i in covers:
        assert (fixed[:, j] - fixed[:, i]).max() <= -1e-3 + 1e-12, (layers[j], layers[i])
    order = [pair for pair in covering_order(covers)]
    shirt, pant = layers.index("shirt"), layers.index("pant")
    assert order.index((shirt, 0)) < order.index((pant, shirt))


def test_a_covering_cycle_is_an_error():
    from lgnprep.errors import LgnprepError
    from lgnprep.net.infer import covering_order

    with pytest.raises(LgnprepError, match="cycle"):
        covering_order([(1, 2), (2, 1)])
