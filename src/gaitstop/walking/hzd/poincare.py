"""The Poincaré return map of the closed-loop walker, on the section just after impact.

``P(x⁺) = Δ(x⁻)``: simulate a step from the post-impact state x⁺ to the next
touchdown x⁻ and apply the impact map. A periodic gait is a fixed point
``P(x*) = x*``; it is exponentially stable when the eigenvalues of the
numerical Jacobian ∂P/∂x at x* lie inside the unit circle (Westervelt et al.
ch. 4). The image of P lies on the section (the new swing foot on the
ground), so one eigenvalue is zero up to the differencing error.
"""

from __future__ import annotations

import numpy as np

from gaitstop.walking.hzd.controller import HZDController
from gaitstop.walking.hzd.hybrid_simulation import StepResult, simulate_step
from gaitstop.walking.model.impact import ImpactMap


class ReturnMap:
    """P: post-impact state → next post-impact state.

    Parameters
    ----------
    controller : HZDController
    time_step : float
        RK4 step of the simulation, s.
    """

    def __init__(self, controller: HZDController, time_step: float = 1e-3):
        self.controller = controller
        self.time_step = time_step
        self.impact_map = ImpactMap(controller.walker)

    def step(self, x_plus: np.ndarray) -> StepResult:
        """The simulated step from x⁺."""
        return simulate_step(
            self.controller, x_plus, impact_map=self.impact_map, time_step=self.time_step
        )

    def __call__(self, x_plus: np.ndarray) -> np.ndarray:
        """P(x⁺)."""
        return self.step(x_plus).impact.state

    def jacobian(self, x: np.ndarray, perturbation: float = 1e-6) -> np.ndarray:
        """∂P/∂x at x by central differences, shape (2n, 2n)."""
        columns = []
        for index in range(x.size):
            offset = np.zeros_like(x)
            offset[index] = perturbation
            columns.append((self(x + offset) - self(x - offset)) / (2.0 * perturbation))
        return np.column_stack(columns)

    def fixed_point(
        self, guess: np.ndarray, tolerance: float = 1e-10, max_iterations: int = 8
    ) -> tuple[np.ndarray, float]:
        """Newton's method on P(x) − x = 0 from ``guess``.

        Returns
        -------
        x_star : numpy.ndarray
        residual : float
            ‖P(x*) − x*‖_∞ at the returned point.
        """
        x = np.asarray(guess, dtype=float)
        residual = self(x) - x
        for _ in range(max_iterations):
            if np.abs(residual).max() <= tolerance:
                break
            jacobian = self.jacobian(x)
            x = x - np.linalg.solve(jacobian - np.eye(x.size), residual)
            residual = self(x) - x
        return x, float(np.abs(residual).max())
