"""The Python solver's models (:mod:`gaitstop.ddp.problem`) from CasADi functions.

Derivatives along a trajectory are one call of the node function mapped over
the nodes (``casadi.Function.map``), so a model costs one CasADi call per
backward pass, not one per node; the mapped functions are made once per
trajectory length. What the solver asks node by node (the next state, a
cost, a constraint's rows) goes through CasADi's buffer interface
(:class:`~gaitstop.codegen.BufferedFunction`), some 40 times cheaper a call
than CasADi's ordinary one.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from gaitstop.codegen import BufferedFunction
from gaitstop.ddp.problem import CostDerivatives


class Pointwise:
    """One node's evaluation of CasADi expressions, as dense numpy arrays.

    Parameters
    ----------
    name : str
    inputs : list of casadi.SX
        The symbols, in call order.
    outputs : list of casadi.SX
        Expressions in them; each is returned as a (rows, cols) array, or a
        vector of its entries when it is a column.
    """

    def __init__(self, name: str, inputs: list[ca.SX], outputs: list[ca.SX]):
        function = ca.Function(name, inputs, [ca.densify(o) for o in outputs])
        self._shapes = [o.shape for o in outputs]
        # CasADi is column-major: a (rows, cols) result is the memory of a (cols, rows) array
        self._function = BufferedFunction(
            function, results=[(cols, rows) for rows, cols in self._shapes]
        )

    def __call__(self, *values: np.ndarray) -> list[np.ndarray]:
        """The outputs at one node (copies)."""
        results = self._function(*values)
        return [
            r[0].copy() if cols == 1 else r.T.copy() for r, (_, cols) in zip(results, self._shapes)
        ]


class _Mapped:
    """``function`` mapped over n nodes, made once per n; its results as node-first arrays."""

    def __init__(self, function: ca.Function):
        self.function = function
        self._maps: dict[int, ca.Function] = {}

    def __call__(self, *columns: np.ndarray) -> list[np.ndarray]:
        """Evaluate at every node: arguments (n, k) arrays; results (n, rows, cols)."""
        n = columns[0].shape[0]
        if n not in self._maps:
            self._maps[n] = self.function.map(n)
        outputs = self._maps[n](*(np.asarray(c, dtype=float).T for c in columns))
        if not isinstance(outputs, (list, tuple)):
            outputs = [outputs]
        stacked = []
        for index, output in enumerate(outputs):
            rows, cols = self.function.size_out(index)
            stacked.append(np.array(output).reshape(rows, n, cols).transpose(1, 0, 2))
        return stacked


class CasadiDynamics:
    """:class:`~gaitstop.ddp.problem.Dynamics` of ``x⁺ = F(x, u)`` given in CasADi.

    Parameters
    ----------
    state, control : casadi.SX
    next_state : casadi.SX
        F in ``state`` and ``control``.
    time_step : float
    """

    def __init__(self, state: ca.SX, control: ca.SX, next_state: ca.SX, time_step: float):
        self.state_dimension, self.control_dimension = state.numel(), control.numel()
        self.time_step = time_step
        self._step = Pointwise("step", [state, control], [next_state])
        self._jacobians = _Mapped(
            ca.Function(
                "dynamics_jacobians",
                [state, control],
                [ca.jacobian(next_state, state), ca.jacobian(next_state, control)],
            )
        )

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The next state."""
        return self._step(x, u)[0]

    def derivatives(self, xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``F_x`` (N, nx, nx) and ``F_u`` (N, nx, nu)."""
        fx, fu = self._jacobians(xs, us)
        return fx, fu


class CasadiRunningCost:
    """:class:`~gaitstop.ddp.problem.Cost` from a cost model ``(L, [L_x, L_u], Hessian blocks)``.

    The model is what :class:`~gaitstop.ddp.casadi_problem.CasadiProblem`
    takes, so both solvers read the same gradient and Hessian.
    """

    def __init__(self, state: ca.SX, control: ca.SX, model: tuple):
        value, (lx, lu), ((lxx, _), (lux, luu)) = model
        self._value = Pointwise("running_cost", [state, control], [value])
        self._derivatives = _Mapped(
            ca.Function("running_derivatives", [state, control], [lx, lu, lxx, luu, lux])
        )

    def value(self, x: np.ndarray, u: np.ndarray) -> float:
        """L at one node."""
        return float(self._value(x, u)[0][0])

    def derivatives(self, xs: np.ndarray, us: np.ndarray) -> CostDerivatives:
        """Derivatives at every node."""
        lx, lu, lxx, luu, lux = self._derivatives(xs, us)
        return CostDerivatives(lx[:, :, 0], lu[:, :, 0], lxx, luu, lux)


class CasadiTerminalCost:
    """:class:`~gaitstop.ddp.problem.TerminalCost` from a model ``(Φ, [Φ_x], [[Φ_xx]])``."""

    def __init__(self, state: ca.SX, model: tuple):
        value, (gradient,), ((hessian,),) = model
        self._value = Pointwise("terminal_cost", [state], [value])
        self._derivatives = Pointwise("terminal_derivatives", [state], [gradient, hessian])

    def value(self, x: np.ndarray) -> float:
        """Φ at the final state."""
        return float(self._value(x)[0][0])

    def derivatives(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``Φ_x`` (nx,) and ``Φ_xx`` (nx, nx)."""
        gradient, hessian = self._derivatives(x)
        return gradient, hessian
