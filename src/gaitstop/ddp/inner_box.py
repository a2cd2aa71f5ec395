"""The thesis's reduction of a polytope of control steps to a box (§4.3.1).

The thesis's code searched a grid (``res = 200``) for the admissible range of
each control. gaitstop does the same exactly: for each control, the interval
of steps along that axis (the others held at the nominal) that satisfies every
row; then the box is shrunk uniformly about the nominal until its every corner
satisfies every row, so that the box lies inside the polytope. With one
control, or rows that involve one control each, the box is the polytope.
"""

from __future__ import annotations

import numpy as np


def inner_box(
    G: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A box ``[a, b] ∋ 0`` inside ``{δu : G δu ≤ g, lower ≤ δu ≤ upper}``.

    Parameters
    ----------
    G : numpy.ndarray
        (p, m) rows.
    g : numpy.ndarray
        (p,); negative entries (a slightly infeasible nominal) count as zero.
    lower, upper : numpy.ndarray
        (m,) static bounds on the step, ``lower ≤ 0 ≤ upper``.

    Returns
    -------
    a, b : numpy.ndarray
        The box's corners.
    """
    g = np.maximum(g, 0.0)
    a, b = lower.astype(float).copy(), upper.astype(float).copy()
    for j in range(G.shape[1]):
        column = G[:, j]
        positive, negative = column > 0.0, column < 0.0
        if positive.any():
            b[j] = min(b[j], np.min(g[positive] / column[positive]))
        if negative.any():
            a[j] = max(a[j], np.max(g[negative] / column[negative]))
    with np.errstate(invalid="ignore"):
        corner = np.where(G > 0.0, G * b, np.where(G < 0.0, G * a, 0.0)).sum(axis=1)
    over = corner > g
    if over.any():
        scale = float(np.min(g[over] / corner[over]))
        a, b = scale * a, scale * b
    return a, b
