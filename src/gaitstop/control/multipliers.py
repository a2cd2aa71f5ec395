"""The multipliers of the MPC plan's kinematic rows: evaluated, updated, carried on.

With ``MPCSettings.constraints="multipliers"`` the planner's cost holds the
joint-limit and ground-clearance rows of
:func:`~gaitstop.control.mpc_problem.held_rows` with an augmented Lagrangian
term whose multipliers λ are parameters of each node. One iteration per
replan and one first-order update per replan make the scheme a real-time
augmented Lagrangian: where a plan crosses a row, its multiplier grows replan
by replan until the plan keeps it; where the plan keeps it with room, the
multiplier falls back to 0 and the plan is the barriers' alone. Multipliers
travel with the plan's nodes in time, as the plan does.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from gaitstop.codegen import BufferedFunction, compile_function
from gaitstop.control.mpc_problem import StandingRows, held_rows
from gaitstop.ddp.casadi_problem import updated_multipliers


class RowMultipliers:
    """The held rows of a plan at its nodes, and the update of their multipliers.

    Parameters
    ----------
    pieces : StandingRows
        The planner's rows (:func:`~gaitstop.control.mpc_problem.standing_rows`).
    horizon : int
        N.
    penalty : float
        ρ of the augmented Lagrangian (per second per unit row²); also the
        multipliers' ceiling.

    Attributes
    ----------
    size : int
        Held rows per node (r): the multipliers of a plan are (N+1, r).
    """

    def __init__(self, pieces: StandingRows, horizon: int, penalty: float):
        running, terminal, index = held_rows(pieces)
        self.size, self.horizon, self.penalty = running.numel(), horizon, float(penalty)
        nz, nu = pieces.z.numel(), pieces.u.numel()
        xs, us = ca.MX.sym("xs", nz, horizon + 1), ca.MX.sym("us", nu, horizon)
        at_nodes = ca.Function("held_rows", [pieces.z, pieces.u], [running]).map(horizon)
        at_end = ca.Function("held_terminal_rows", [pieces.z], [terminal])
        last = ca.MX.zeros(self.size, 1)
        last[index.tolist()] = at_end(xs[:, horizon])
        rows = ca.Function(
            "plan_held_rows", [xs, us], [ca.horzcat(at_nodes(xs[:, :horizon], us), last)]
        )
        self._rows = BufferedFunction(
            compile_function(rows),
            [(horizon + 1, nz), (horizon, nu)],
            [(horizon + 1, self.size)],
        )

    def zeros(self) -> np.ndarray:
        """No row held: (N+1, r) zeros."""
        return np.zeros((self.horizon + 1, self.size))

    def rows(self, xs: np.ndarray, us: np.ndarray) -> np.ndarray:
        """The held rows at the plan's nodes, (N+1, r); at node N the terminal ones, 0 elsewhere.

        Parameters
        ----------
        xs, us : numpy.ndarray
            (N+1, nz) and (N, nu).
        """
        return self._rows(xs, us)[0].copy()

    def updated(self, multipliers: np.ndarray, xs: np.ndarray, us: np.ndarray) -> np.ndarray:
        """λ ← min(max(0, λ − ρ c), ρ) with the rows of the plan ``(xs, us)``."""
        return updated_multipliers(multipliers, self.rows(xs, us), self.penalty, self.penalty)

    def shifted(
        self, multipliers: np.ndarray, interval: np.ndarray, beyond: np.ndarray
    ) -> np.ndarray:
        """The multipliers at a new grid's nodes.

        Parameters
        ----------
        multipliers : numpy.ndarray
            (N+1, r) at the last plan's nodes.
        interval : numpy.ndarray
            For nodes 0..N−1 of the new grid, the last plan's interval each lies in.
        beyond : numpy.ndarray
            For those nodes, whether they lie past the last plan's end (then 0).
            Node N keeps the last plan's terminal multipliers.
        """
        shifted = np.zeros_like(multipliers)
        shifted[:-1] = np.where(beyond[:, None], 0.0, multipliers[interval])
        shifted[-1] = multipliers[-1]
        return shifted
