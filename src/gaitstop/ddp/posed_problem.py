"""An optimal control problem posed in CasADi expressions, for either DDP solver.

The user writes the dynamics, the costs and the constraints in CasADi SX
symbols of the state x and the control u; :class:`Problem` checks them,
takes their derivatives and solves with

- ``solver="python"``: :class:`~gaitstop.ddp.ConstrainedDDP` (the thesis's
  method: control bounds and rows as constraints of each node's QP, state
  inequalities through eq. 57), or
- ``solver="compiled"``: :class:`~gaitstop.ddp.compiled_ilqr.CompiledILQR`
  (one iteration as generated C), which clips the controls to their bounds
  in every rollout and takes the other rows only as a
  :class:`~gaitstop.ddp.inequalities.RelaxedBarrier` cost.

Both read the same derivatives: the exact gradient and Hessian of each cost,
and, in the barrier form, the barrier's Gauss-Newton Hessian.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import casadi as ca
import numpy as np

from gaitstop.ddp.casadi_models import CasadiDynamics, CasadiRunningCost, CasadiTerminalCost
from gaitstop.ddp.casadi_problem import CasadiProblem, with_barrier
from gaitstop.ddp.compiled_ilqr import CompiledILQR
from gaitstop.ddp.constraints import ControlBounds
from gaitstop.ddp.inequalities import ControlInequality, RelaxedBarrier, StateInequality
from gaitstop.ddp.integrators import INTEGRATORS, discretise
from gaitstop.ddp.problem import ShootingProblem
from gaitstop.ddp.solution import Solution
from gaitstop.ddp.solver import ConstrainedDDP, SolverOptions
from gaitstop.errors import ProblemDefinitionError, SettingError, UnsupportedConstraintError
from gaitstop.numbers import is_real, is_whole

SOLVERS = ("python", "compiled")


def _symbols(name: str, value) -> ca.SX:
    """``value`` if it is a column of distinct CasADi SX symbols."""
    if not isinstance(value, ca.SX):
        kind = type(value).__name__
        raise ProblemDefinitionError(name, f"CasADi SX symbols expected, got {kind}")
    if value.numel() == 0 or not value.is_column() or not value.is_valid_input():
        raise ProblemDefinitionError(name, "a non-empty column of distinct symbols expected")
    return value


def _expression(name: str, value, rows: int | None, symbols: ca.SX, allowed: str) -> ca.SX:
    """``value`` as an SX column (``rows`` of them when given) in ``symbols`` only."""
    if isinstance(value, ca.MX):
        raise ProblemDefinitionError(name, "CasADi SX expressions expected, got MX")
    try:
        expression = ca.SX(value)
    except (NotImplementedError, TypeError, RuntimeError) as error:
        raise ProblemDefinitionError(name, f"not a CasADi expression ({error})") from None
    if not expression.is_column() or (rows is not None and expression.numel() != rows):
        shape = "a scalar" if rows == 1 else f"a column of {rows} rows" if rows else "a column"
        raise ProblemDefinitionError(name, f"{shape} expected, got shape {expression.shape}")
    free = [str(s) for s in ca.symvar(expression) if not ca.depends_on(s, symbols)]
    if free:
        raise ProblemDefinitionError(name, f"depends on {free}, not only on {allowed}")
    return expression


def _vector(name: str, value, size: int) -> np.ndarray:
    """``value`` as a float vector of ``size`` entries with no NaN."""
    try:
        vector = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()
    except (TypeError, ValueError):
        raise ProblemDefinitionError(name, f"{size} numbers expected, got {value!r}") from None
    if np.any(np.isnan(vector)):
        raise ProblemDefinitionError(name, f"NaN entries: {vector}")
    return vector


def _exact_model(value: ca.SX, variables: list[ca.SX]) -> tuple:
    """``(value, gradients, Hessian blocks)`` of a cost, exact, in the solvers' layout."""
    gradients = [ca.gradient(value, v) for v in variables]
    hessian = [[ca.jacobian(g, v) for v in variables] for g in gradients]
    return value, gradients, hessian


class Problem:
    """``min Φ(x_N) + Σ_{i<N} L(x_i, u_i)`` s.t. ``x_{i+1} = F(x_i, u_i)`` and constraints.

    Give exactly one of ``next_state`` (discrete dynamics, eq. 40) and
    ``state_derivative`` (continuous, discretised with ``integrator`` over
    ``time_step``). Every expression is CasADi SX in the symbols ``state``
    and ``control`` only (the terminal cost and state inequalities in the
    state only).

    Parameters
    ----------
    state, control : casadi.SX
        Columns of symbols x (nx) and u (nu).
    running_cost : casadi.SX
        L(x, u), a scalar.
    terminal_cost : casadi.SX
        Φ(x), a scalar.
    x0 : array_like
        Initial state (nx,), finite.
    horizon : int
        N ≥ 1 control intervals.
    next_state : casadi.SX, optional
        F(x, u), a column of nx rows.
    state_derivative : casadi.SX, optional
        f(x, u) of ``ẋ = f(x, u)``, a column of nx rows.
    time_step : float, optional
        h > 0, s: required with ``state_derivative``; with ``next_state`` for
        information only (default 1).
    integrator : str
        "rk4" (default) or "euler", for ``state_derivative``.
    control_bounds : tuple of array_like, optional
        ``(lower, upper)``, each (nu,) or a scalar; entries may be infinite.
    constraints : sequence
        :class:`~gaitstop.ddp.inequalities.StateInequality` and
        :class:`~gaitstop.ddp.inequalities.ControlInequality` objects.
    name : str

    Raises
    ------
    ProblemDefinitionError
        Naming the part at fault: symbols that are not SX columns, an
        expression of the wrong shape or in other symbols, a non-scalar cost,
        a non-finite x0, a horizon below 1, bounds with NaN or lower > upper,
        an unknown integrator, a state inequality that depends on u or a
        control inequality that does not, α not positive.

    Attributes
    ----------
    state, control, next_state : casadi.SX
        The symbols and F (discretised when posed continuous).
    running_model, terminal_model : tuple
        Each cost with its gradients and Hessian blocks, the layout of
        :class:`~gaitstop.ddp.casadi_problem.CasadiProblem` (exact Hessians,
        which may be indefinite: the solvers' regularisation handles that).
    x0 : numpy.ndarray
    horizon : int
    time_step : float
    lower, upper : numpy.ndarray
        The control bounds (±inf where none).
    constraints : tuple
        The inequalities, checked.
    name : str

    Notes
    -----
    What the compiled route does differently, so that no different problem
    is solved unasked: it keeps the control bounds by clipping every rollout
    (its iterates equal the Python DDP's while no bound binds in the Python
    DDP's box QP, and part from them where one does); it holds no rows (they
    raise :class:`~gaitstop.errors.UnsupportedConstraintError` unless a
    :class:`~gaitstop.ddp.inequalities.RelaxedBarrier` is given, which
    solves the stated :meth:`barrier_form`); it is first-order iLQR with
    control regularisation (``SolverOptions.second_order`` and
    ``regularisation="state"`` raise ``ValueError``).

    Examples
    --------
    >>> import casadi as ca
    >>> x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    >>> problem = Problem(
    ...     x, u, next_state=ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]),
    ...     running_cost=ca.sumsqr(x) + 0.1 * ca.sumsqr(u), terminal_cost=10 * ca.sumsqr(x),
    ...     x0=[1.0, 0.0], horizon=20, control_bounds=(-1.0, 1.0))
    >>> solution = problem.solve()
    >>> bool(solution.converged), solution.constraint_violation
    (True, 0.0)
    """

    def __init__(
        self,
        state: ca.SX,
        control: ca.SX,
        *,
        running_cost: ca.SX,
        terminal_cost: ca.SX,
        x0,
        horizon: int,
        next_state: ca.SX | None = None,
        state_derivative: ca.SX | None = None,
        time_step: float | None = None,
        integrator: str = "rk4",
        control_bounds: tuple | None = None,
        constraints: Sequence = (),
        name: str = "problem",
    ):
        self.state, self.control = _symbols("state", state), _symbols("control", control)
        if ca.depends_on(self.state, self.control):
            raise ProblemDefinitionError("control", "shares symbols with the state")
        nx, nu = self.state.numel(), self.control.numel()
        both = ca.vertcat(self.state, self.control)
        self.next_state = self._dynamics(
            next_state, state_derivative, time_step, integrator, both, nx
        )
        self.time_step = 1.0 if time_step is None else float(time_step)
        running = _expression("running_cost", running_cost, 1, both, "x and u")
        terminal = _expression("terminal_cost", terminal_cost, 1, self.state, "x")
        self.running_model = _exact_model(running, [self.state, self.control])
        self.terminal_model = _exact_model(terminal, [self.state])
        self.x0 = _vector("x0", x0, nx)
        if not np.all(np.isfinite(self.x0)):
            raise ProblemDefinitionError("x0", f"non-finite entries: {self.x0}")
        if not is_whole(horizon) or horizon < 1:
            raise ProblemDefinitionError("horizon", f"a whole number ≥ 1 expected, got {horizon!r}")
        self.horizon = int(horizon)
        self.lower, self.upper = self._bounds(control_bounds, nu)
        self.constraints = tuple(self._constraint(c, both) for c in constraints)
        self.name = name
        self._shooting: ShootingProblem | None = None
        self._compiled: dict[SolverOptions, CompiledILQR] = {}

    # --- checks ----------------------------------------------------------------------

    def _dynamics(self, next_state, state_derivative, time_step, integrator, both, nx) -> ca.SX:
        if (next_state is None) == (state_derivative is None):
            raise ProblemDefinitionError(
                "dynamics", "give exactly one of next_state and state_derivative"
            )
        if next_state is not None:
            expression = _expression("next_state", next_state, nx, both, "x and u")
            if time_step is not None and not (is_real(time_step) and 0 < time_step < np.inf):
                raise ProblemDefinitionError("time_step", f"h > 0 expected, got {time_step!r}")
            return expression
        derivative = _expression("state_derivative", state_derivative, nx, both, "x and u")
        if not (is_real(time_step) and 0 < time_step < np.inf):
            raise ProblemDefinitionError(
                "time_step", f"h > 0 is needed with state_derivative, got {time_step!r}"
            )
        if integrator not in INTEGRATORS:
            raise ProblemDefinitionError(
                "integrator", f"{integrator!r} is not one of {INTEGRATORS}"
            )
        return discretise(derivative, self.state, self.control, time_step, integrator)

    @staticmethod
    def _bounds(control_bounds, nu: int) -> tuple[np.ndarray, np.ndarray]:
        if control_bounds is None:
            return np.full(nu, -np.inf), np.full(nu, np.inf)
        if len(control_bounds) != 2:
            raise ProblemDefinitionError("control_bounds", "(lower, upper) expected")
        lower = _vector("control_bounds lower", control_bounds[0], nu)
        upper = _vector("control_bounds upper", control_bounds[1], nu)
        if np.any(lower > upper):
            raise ProblemDefinitionError(
                "control_bounds", f"lower {lower} above upper {upper} somewhere"
            )
        return lower, upper

    def _constraint(self, constraint, both: ca.SX):
        if isinstance(constraint, StateInequality):
            expression = _expression(constraint.name, constraint.expression, None, self.state, "x")
            if not (is_real(constraint.alpha) and 0 < constraint.alpha < np.inf):
                raise ProblemDefinitionError(
                    constraint.name, f"alpha > 0 expected, got {constraint.alpha!r}"
                )
            return StateInequality(expression, float(constraint.alpha), constraint.name)
        if isinstance(constraint, ControlInequality):
            expression = _expression(constraint.name, constraint.expression, None, both, "x and u")
            if not ca.depends_on(expression, self.control):
                raise ProblemDefinitionError(
                    constraint.name,
                    "does not depend on the control: pose it as a StateInequality",
                )
            return ControlInequality(expression, constraint.name)
        raise ProblemDefinitionError(
            "constraints", f"StateInequality or ControlInequality expected, got {constraint!r}"
        )

    # --- the solvers' forms ----------------------------------------------------------

    @property
    def state_dimension(self) -> int:
        """nx."""
        return self.state.numel()

    @property
    def control_dimension(self) -> int:
        """nu."""
        return self.control.numel()

    def shooting_problem(self) -> ShootingProblem:
        """The problem as the Python solver takes it (built once)."""
        if self._shooting is None:
            finite = np.any(np.isfinite(self.lower)) or np.any(np.isfinite(self.upper))
            bounds = (ControlBounds(self.lower, self.upper),) if finite else ()
            rows = tuple(
                c.constraint(self.state)
                if isinstance(c, StateInequality)
                else c.constraint(self.state, self.control)
                for c in self.constraints
            )
            self._shooting = ShootingProblem(
                dynamics=CasadiDynamics(self.state, self.control, self.next_state, self.time_step),
                running_cost=CasadiRunningCost(self.state, self.control, self.running_model),
                terminal_cost=CasadiTerminalCost(self.state, self.terminal_model),
                x0=self.x0,
                horizon=self.horizon,
                constraints=bounds + rows,
                name=self.name,
            )
        return self._shooting

    def barrier_form(self, barrier: RelaxedBarrier) -> Problem:
        """The same problem with every constraint row replaced by ``barrier``'s cost.

        The rows are eq. 57's ``∂h/∂x (F(x, u) − x) + α h(x)`` for a state
        inequality and ``g(x, u)`` for a control inequality, priced at nodes
        0 … N−1; the control bounds stay as they are. This is the problem the
        compiled solver solves when given a barrier, and the Python solver
        can solve it too (the same iterates while no bound is active).
        """
        if not self.constraints:
            return self
        rows = ca.vertcat(*[c.rows(self.state, self.next_state) for c in self.constraints])
        form = copy.copy(self)
        form.running_model = with_barrier(
            self.running_model,
            [self.state, self.control],
            rows,
            barrier.weight,
            barrier.relaxation,
        )
        form.constraints = ()
        form.name = (
            f"{self.name}, rows as a barrier (ρ = {barrier.weight:g}, δ = {barrier.relaxation:g})"
        )
        form._shooting, form._compiled = None, {}
        return form

    def compiled_solver(self, options: SolverOptions | None = None) -> CompiledILQR:
        """The compiled iLQR of this problem (generated and compiled once per options).

        The first build generates and compiles C: seconds for short horizons,
        a minute or more for N = 500 (the library is cached on disk, see
        :mod:`gaitstop.codegen`).

        Raises
        ------
        UnsupportedConstraintError
            The problem has constraint rows: the compiled solver holds only
            control bounds (by clipping); solve :meth:`barrier_form` instead.
        ValueError
            Options the compiled iteration does not implement.
        """
        if self.constraints:
            raise UnsupportedConstraintError(
                "compiled",
                self.constraints[0].name,
                "it keeps only control bounds (by clipping); pass barrier=RelaxedBarrier(...)"
                " to take the rows as a relaxed barrier cost",
            )
        options = options or SolverOptions()
        if options not in self._compiled:
            problem = CasadiProblem(
                self.state,
                self.control,
                self.next_state,
                self.running_model,
                self.terminal_model,
                self.horizon,
                self.lower,
                self.upper,
                time_step=self.time_step,
            )
            self._compiled[options] = CompiledILQR(problem, options)
        return self._compiled[options]

    # --- solving ---------------------------------------------------------------------

    def solve(
        self,
        solver: str = "python",
        initial_controls=None,
        options: SolverOptions | None = None,
        barrier: RelaxedBarrier | None = None,
    ) -> Solution:
        """Solve from the rollout of ``initial_controls`` (default zero).

        Parameters
        ----------
        solver : str
            "python" (constraints held as the thesis does) or "compiled"
            (control bounds by clipping, rows only with ``barrier``).
        initial_controls : array_like, optional
            (N, nu), finite.
        options : SolverOptions, optional
            The compiled solver uses its schedule, line search and
            tolerances; it implements only ``regularisation="control"`` and
            first-order iLQR.
        barrier : RelaxedBarrier, optional
            Solve :meth:`barrier_form` instead (either solver).

        Returns
        -------
        Solution
            Never raises for a numerical failure: its status says what happened.

        Raises
        ------
        SettingError
            An unknown ``solver``.
        ProblemDefinitionError
            ``initial_controls`` of the wrong shape or not finite.
        UnsupportedConstraintError
            The compiled solver on rows without a barrier.
        """
        if solver not in SOLVERS:
            raise SettingError("solver", solver, f"one of {SOLVERS}")
        controls = self._initial_controls(initial_controls)
        posed = self if barrier is None else self.barrier_form(barrier)
        if solver == "python":
            result = ConstrainedDDP(posed.shooting_problem(), options).solve(controls)
        else:
            result = posed.compiled_solver(options).solve(self.x0, controls)
        return self.judge(solver, result, barrier)

    def judge(self, solver: str, result, barrier: RelaxedBarrier | None = None) -> Solution:
        """A :class:`Solution` of ``result`` (a DDPResult), with cost and violation as posed."""
        shooting = self.shooting_problem()
        return Solution(
            solver=solver,
            result=result,
            cost=shooting.cost(result.xs, result.us),
            constraint_violation=ConstrainedDDP(shooting).violation(result.xs, result.us),
            barrier=barrier,
        )

    def _initial_controls(self, initial_controls) -> np.ndarray:
        shape = (self.horizon, self.control_dimension)
        if initial_controls is None:
            return np.zeros(shape)
        controls = np.asarray(initial_controls, dtype=float)
        if controls.shape != shape:
            raise ProblemDefinitionError(
                "initial_controls", f"shape {shape} expected, got {controls.shape}"
            )
        if not np.all(np.isfinite(controls)):
            raise ProblemDefinitionError("initial_controls", "non-finite entries")
        return controls
