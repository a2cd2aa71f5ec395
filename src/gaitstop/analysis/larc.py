"""The Lie algebra rank condition (thesis §3.5, eq. 37).

For ``ẋ = f(x) + Σ_j g_j(x) u_j`` the distribution spanned by the input fields
and their iterated brackets with the drift, ``{ad_f^i g_j : 0 ≤ i ≤ k}``
(``ad_f g = [f, g] = ∂g/∂x f − ∂f/∂x g``), is evaluated from exact derivatives
of the symbolic twin; its rank and singular values tell how far from
rank-deficient a state is.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.model.standing_model import StandingModel
from gaitstop.model.symbolic_twin import SymbolicTwin

RANK_TOLERANCE = 1e-8


def lie_bracket(X: ca.SX, Y: ca.SX, state: ca.SX) -> ca.SX:
    """``[X, Y] = ∂Y/∂x · X − ∂X/∂x · Y``."""
    return ca.jtimes(Y, state, X) - ca.jtimes(X, state, Y)


@dataclass(frozen=True)
class LarcResult:
    """Rank of the bracket distribution at one state.

    Attributes
    ----------
    rank : int
    dimension : int
        The state dimension (full rank).
    singular_values : numpy.ndarray
        Of the matrix of fields, largest first.
    field_names : tuple of str
    """

    rank: int
    dimension: int
    singular_values: np.ndarray
    field_names: tuple

    @property
    def full_rank(self) -> bool:
        """Whether the LARC holds at this state."""
        return self.rank == self.dimension


class BracketDistribution:
    """Compiled ``[g_j, ad_f g_j, …, ad_f^k g_j]`` of a control-affine system.

    Parameters
    ----------
    state : casadi.SX
        The state symbol.
    drift : casadi.SX
        f(x).
    inputs : casadi.SX
        Columns g_j(x), shape (dim x, m).
    order : int
        k, the number of brackets with the drift.
    """

    def __init__(self, state: ca.SX, drift: ca.SX, inputs: ca.SX, order: int):
        fields, names = [], []
        for j in range(inputs.shape[1]):
            field = inputs[:, j]
            for i in range(order + 1):
                fields.append(field)
                names.append(f"ad_f^{i} g_{j + 1}")
                field = lie_bracket(drift, field, state)
        self.dimension = state.numel()
        self.field_names = tuple(names)
        self.function = ca.Function("brackets", [state], [ca.horzcat(*fields)], {"cse": True})

    def evaluate(self, x: np.ndarray) -> LarcResult:
        """Rank and singular values at state x."""
        matrix = np.array(self.function(x))
        singular = np.linalg.svd(matrix, compute_uv=False)
        scale = max(1.0, singular[0]) if singular.size else 1.0
        rank = int(np.sum(singular > RANK_TOLERANCE * scale))
        return LarcResult(rank, self.dimension, singular, self.field_names)


def standing_distribution(biped: StandingModel, order: int) -> BracketDistribution:
    """The bracket distribution of a standing model's ``ẋ = f(x) + g(x) u`` (eq. 5)."""
    twin = SymbolicTwin(biped.pin_model)
    n = biped.n_links
    state = ca.vertcat(twin.q, twin.v)
    drift = ca.vertcat(twin.v, ca.solve(twin.D, -twin.n))
    selection = ca.DM(np.vstack([np.zeros((1, n - 1)), np.eye(n - 1)]))
    inputs = ca.vertcat(ca.SX.zeros(n, n - 1), ca.solve(twin.D, selection))
    return BracketDistribution(state, drift, inputs, order)


def larc(biped: StandingModel, x: np.ndarray, order: int = 2) -> LarcResult:
    """The LARC at state x: rank of ``{ad_f^i g_j : i ≤ order}`` (eq. 37).

    Build :func:`standing_distribution` once to evaluate many states.
    """
    return standing_distribution(biped, order).evaluate(biped.check_state(x))
