"""The losses of SPEC.md, on tensors. Shapes: ``B`` items, ``P`` points, ``K`` layer slots.

``present (B, K)`` marks which layer slots an item has (slot 0, the body, always); sums run over
present slots only and are averaged over points and items.
"""

import torch

#: λ of the covering loss (SPEC.md, the paper's value).
COV_LAMBDA = 0.2
#: λ of the eikonal term of the IGR loss (the IGR paper's 0.1; SPEC gives no value).
IGR_LAMBDA = 0.1


def sdf_loss(predicted, target, present):
    """``L_sdf = Σ_i |s_i - ŝ_i|``: predicted, target ``(B, P, K)``."""
    per_slot = (predicted - target).abs().mean(dim=1)  # (B, K)
    return (per_slot * present).sum(dim=1).mean()


def gif_loss(predicted, target, present):
    """``L_gif = Σ_{i>=1} |h_i - ĥ_i|`` over garment slots (slot 0, the body, excluded)."""
    per_slot = (predicted - target).abs().mean(dim=1)
    return (per_slot[:, 1:] * present[:, 1:]).sum(dim=1).mean()


def igr_loss(s_surface, grad_surface, normals, grad_all, on_surface_mask, lam=IGR_LAMBDA):
    """``L_igr = τ(p)(|s| + ||∇s - n||) + λ(||∇s|| - 1)^2``.

    ``s_surface (M,)`` and ``grad_surface (M, 3)``: the layer's prediction at its own surface
    points (τ = 1) with ground-truth normals ``normals (M, 3)``; ``grad_all (Q, 3)``: gradients at
    every point the eikonal term covers. ``on_surface_mask`` selects valid surface rows.
    """
    if on_surface_mask.any():
        surface = (s_surface.abs() + (grad_surface - normals).norm(dim=-1))[on_surface_mask].mean()
    else:
        surface = s_surface.sum() * 0
    eikonal = ((grad_all.norm(dim=-1) - 1) ** 2).mean() if len(grad_all) else grad_all.sum() * 0
    return surface + lam * eikonal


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
