"""Open-region field and Garment Indication Field (GIF) of SPEC.md."""

import numpy as np

from lgnprep.conventions import GIF_DELTA, W_H


def open_region(w, w_h=W_H):
    """Open-region field ``h'(p) = W(p) * (W(p) - w_h)``.

    Parameters
    ----------
    w : (N,) float
        Winding numbers.
    w_h : float
        Threshold in (0.5, 1).

    Returns
    -------
    h : (N,) float64
    """
    if not 0.5 < w_h < 1.0:
        raise ValueError(f"w_h must lie in (0.5, 1), got {w_h}")
    w = np.asarray(w, dtype=np.float64)
    return w * (w - w_h)


def gif(w, w_h=W_H, delta=GIF_DELTA):
    """Garment Indication Field ``(sign(W (W - w_h) - delta) + 1) / 2`` as 0/1.

    1 where the point belongs to the garment (near its cloth, away from its openings), 0
    elsewhere. With the defaults, GIF = 1 exactly where W > 0.7631 or W < -0.0131. The tie
    ``W (W - w_h) == delta``, where the formula gives 0.5, has measure zero and maps to 0: the
    GIF is 1 only where ``h' - delta`` is strictly positive.

    Parameters
    ----------
    w : (N,) float
        Winding numbers.
    w_h, delta : float
        Constants of SPEC.md.

    Returns
    -------
    g : (N,) uint8
    """
    return (open_region(w, w_h) - delta > 0).astype(np.uint8)
