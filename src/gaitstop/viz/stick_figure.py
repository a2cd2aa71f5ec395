"""The standing chain as a stick figure: joint positions, and a 2-D drawing of a configuration."""

from __future__ import annotations

import numpy as np


def chain_points(biped, q: np.ndarray) -> np.ndarray:
    """Plane positions of the pivot, every joint and the chain's tip, shape (n + 1, 2).

    The pivot is the foot point on the ground, or a flat foot's ankle above it.

    Parameters
    ----------
    biped : StandingModel
        The chain (link lengths from its joint positions; the last link's
        length is twice its centre-of-mass offset).
    q : numpy.ndarray
        Link 0's angle from the horizontal, then the relative joint angles (rad).
    """
    chain = biped.chain
    points = [np.array([0.0, biped.foot.ankle_height])]
    angle = 0.0
    for i in range(chain.n_links):
        angle += q[i]
        c, s = np.cos(angle), np.sin(angle)
        if i + 1 < chain.n_links:
            offset = chain.joint_positions[i + 1]
        else:
            offset = 2.0 * chain.coms[i]
            if np.linalg.norm(offset) < 1e-6:
                offset = np.array([0.3, 0.0])
        rotated = np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])
        points.append(points[-1] + rotated)
    return np.array(points)


def draw_configuration(axes, biped, q: np.ndarray, title: str = "configuration") -> None:
    """Draw the chain at ``q`` (links, joints, foot, ground) on a matplotlib ``axes``.

    The upright equilibrium is drawn faintly behind it, and each joint is
    labelled with its coordinate (q0 at the foot: link 0 from the horizontal).
    """
    upright = chain_points(biped, biped.equilibrium[: biped.n_links])
    points = chain_points(biped, q)
    reach = float(np.max(np.abs(np.concatenate([upright, points])))) * 1.15
    axes.axhline(0.0, color="#8c8c8c", linewidth=2.0)
    axes.plot(*upright.T, color="#bbbbbb", linewidth=3.0, solid_capstyle="round", label="upright")
    axes.plot(*points.T, color="#303a4a", linewidth=3.5, solid_capstyle="round", label="q")
    axes.plot(*points[:-1].T, "o", color="white", markeredgecolor="#303a4a", markersize=6)
    axes.plot(0.0, 0.0, "^", color="#c44e52", markersize=9)
    for k, (x, y) in enumerate(points[:-1]):
        axes.annotate(
            f"q{k} = {q[k]:+.2f}", (x, y), xytext=(6, -4), textcoords="offset points", fontsize=7
        )
    axes.set_xlim(-reach, reach)
    axes.set_ylim(-0.1 * reach, 1.1 * reach)
    axes.set_aspect("equal")
    axes.set_xlabel("x (m)")
    axes.set_title(title, fontsize=9)
    axes.legend(fontsize=7, loc="upper left", frameon=False)
