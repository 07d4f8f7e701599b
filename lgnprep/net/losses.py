"""The losses of SPEC.md and of the authors' code, on tensors. ``N`` layer rows (one per present
(item, slot)), ``P`` points. Means run over points, then over rows.
"""

import torch
from torch.nn import functional as F

#: λ of the covering loss (SPEC.md, the paper's value).
COV_LAMBDA = 0.2


def sdf_loss(predicted, target):
    """``L_sdf``: mean ``|s_i - ŝ_i|`` per layer row, averaged over rows; ``(N, P)`` each."""
    return (predicted - target).abs().mean()


def gif_loss(predicted, target, kind="bce"):
    """``L_gif`` over garment rows ``(N, P)``: binary cross-entropy (the authors' code) or
    ``|h_i - ĥ_i|`` (SPEC.md, ``kind="l1"``)."""
    if kind == "l1":
        return (predicted - target).abs().mean()
    return F.binary_cross_entropy(predicted.clamp(1e-6, 1 - 1e-6), target)


def layer_sdf_and_gradient(sdf, points):
    """Each layer's SDF and *its own* gradient: ``sdf((N, P, 3)) -> (N, P)`` evaluated on one copy
    of the points per layer row, so row ``n``'s gradient ``(N, P, 3)`` is that of layer ``n``
    alone (an average over layers would not be a distance field: the eikonal term must act per
    layer)."""
    points = points.clone().requires_grad_(True)
    values = sdf(points)
    (gradient,) = torch.autograd.grad(values.sum(), points, create_graph=True)
    return values, gradient


def igr_loss(s_surface, grad_surface, normals, s_points, grad_points, weights):
    """IGR of each layer's own SDF (Gropp et al. 2020, as the authors weigh it):

    ``w_s |s(x)| + w_n ||∇s(x) - n(x)||`` on the layer's surface samples ``x``, plus
    ``w_e (||∇s(p)|| - 1)^2 + w_z exp(-100 |s(p)|)`` at its SDF samples ``p``.

    ``s_surface (M,)``, ``grad_surface (M, 3)``, ``normals (M, 3)``: the layers' predictions at
    their own surface points; ``s_points (Q,)``, ``grad_points (Q, 3)``: every layer's prediction
    and its gradient *with respect to that layer's own SDF* at the SDF samples.
    ``weights``: ``(w_s, w_n, w_e, w_z)``.
    """
    w_s, w_n, w_e, w_z = weights
    zero = s_points.sum() * 0
    surface = (w_s * s_surface.abs().mean() + w_n * (grad_surface - normals).norm(dim=-1).mean()
               if len(s_surface) else zero)
    eikonal = w_e * ((grad_points.norm(dim=-1) - 1) ** 2).mean() + w_z * torch.exp(-100 * s_points.abs()).mean()
    return surface + eikonal


def covering_loss(s, h, covers, lam=COV_LAMBDA):
    """``L_cov = Σ_j Σ_{i∈C(j)} h_j h_i [max(s_j - s_i, 0) + λ (s_j - s_i)^2]``.

    ``s, h (B, P, K)``; ``covers``: per item a list of ``(j, i)`` slot pairs.
    """
    total = s.new_zeros(())
    for b, pairs in enumerate(covers):
        for j, i in pairs:
            difference = s[b, :, j] - s[b, :, i]
            weight = h[b, :, j] * h[b, :, i]
            total = total + (weight * (torch.clamp(difference, min=0) + lam * difference ** 2)).mean()
    return total / max(len(covers), 1)
