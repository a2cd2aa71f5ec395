"""The record of one closed-loop run: :class:`StabilizeResult`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitstop.errors import OptionalDependencyError, SettingError
from gaitstop.model.standing_model import StandingModel, state_error
from gaitstop.protocols import ControllerLog

FALL_CAUSES = (
    "slip",
    "lift-off",
    "overload",
    "foot roll",
    "toppled",
    "ground strike",
    "joint limit",
)
SLIP_TOLERANCE = 1e-3
"""m: a run whose foot slipped more than this is not a success (a free foot only)."""
SETTLING_TOLERANCE = 1e-2
"""‖x − x*‖ below which a run counts as settled (its ``settling_time``)."""


@dataclass(repr=False)
class StabilizeResult:
    """The record of one run of :func:`gaitstop.simulate` or :func:`gaitstop.stabilize`.

    Attributes
    ----------
    outcome : str
        "converged" (‖x − x*‖ below the tolerance), "fell" (see ``fall_cause``),
        "diverged", "stalled" (at rest away from x*) or "timeout".
    fall_cause : str or None
        First cause of a fall: "slip", "lift-off", "overload" (F_N above
        F_max), "toppled" (link 0 more than π/2 from upright) or "ground
        strike" (a joint, the tip or a link's shape below the ground:
        :func:`~gaitstop.model.ground_clearance.link_outline`; the plants know no
        contact but the foot's, so the run would go on through the floor) or
        "joint limit" (a joint beyond its URDF range, ±π included: the link
        would pass through its neighbour; :mod:`gaitstop.model.joint_limits`).
    t, x, command, torque, grf, mode, lyapunov : numpy.ndarray
        Time series at the control instants: time (s), the plant's true state,
        commanded and actual torque, GRF (F_T, F_N), active controller, V.
    events : list of str
        Contact losses and other notable moments, in order.
    log : ControllerLog
        Switches, V(t_2i), activation counts and DDP activations.
    step_times : numpy.ndarray
        Compute time of each controller call, s (one per instant with a
        computed command: all but the last instant of a run that fell).
    equilibrium : numpy.ndarray
    cone_margin : numpy.ndarray
        Signed distance of the GRF to the boundary of the plant's cone, N.
    slip : numpy.ndarray
        Horizontal drift of the foot's contact point, m (0 on a pinned foot).
    contact : numpy.ndarray
        The plant's contact state at each instant ("held", "slip", …).
    foot_pinned : bool
        Whether the plant holds the foot (then any contact state other than
        "held" is where the foot would have slipped or lifted).
    wall_time : float
        s of wall time for the run.
    biped : StandingModel or None
        The controller's model of the run (for :meth:`plot`, :meth:`to_html`).
    """

    outcome: str
    t: np.ndarray
    x: np.ndarray
    command: np.ndarray
    torque: np.ndarray
    grf: np.ndarray
    mode: np.ndarray
    lyapunov: np.ndarray
    events: list
    log: ControllerLog
    step_times: np.ndarray
    equilibrium: np.ndarray
    cone_margin: np.ndarray
    slip: np.ndarray
    contact: np.ndarray
    foot_pinned: bool = True
    fall_cause: str | None = None
    wall_time: float = 0.0
    biped: StandingModel | None = None

    def plot(self, directory: str | Path = ".") -> list[Path]:
        """Write the four standard figures (joints, GRF in the cone, torques, V) as PNGs.

        Returns
        -------
        list of pathlib.Path
            ``joints.png``, ``grf.png``, ``torques.png``, ``lyapunov.png`` in ``directory``.
        """
        from gaitstop.viz.figures import standard_figures

        model = self._model("plot")
        return standard_figures(self, model.friction_cone, model.name, Path(directory))

    def to_html(self, path: str | Path) -> Path:
        """Write the run as a self-contained meshcat animation (opens offline in a browser)."""
        from gaitstop.viz.scene import write_animation_html

        return write_animation_html(self, self._model("to_html"), Path(path))

    def inline(self, height: int = 520):
        """The animation for a Jupyter notebook: an ``IPython.display.HTML`` iframe.

        The page is embedded whole (``srcdoc``), so it plays in the saved
        notebook too, with no server.

        Raises
        ------
        OptionalDependencyError
            IPython is not installed.
        """
        import html
        import tempfile

        try:
            from IPython.display import HTML
        except ImportError as error:
            raise OptionalDependencyError("IPython", "dev", "inline display") from error
        with tempfile.TemporaryDirectory() as scratch:
            page = self.to_html(Path(scratch) / "animation.html").read_text()
        return HTML(
            f'<div><iframe srcdoc="{html.escape(page)}" style="width: 100%;'
            f' height: {int(height)}px; border: 0"></iframe></div>'
        )

    def show(self, path: str | Path | None = None) -> Path:
        """Write the animation (to ``path``, default a temporary file) and open it in a browser."""
        import tempfile
        import webbrowser

        if path is None:
            path = Path(tempfile.mkdtemp(prefix="gaitstop-")) / "animation.html"
        written = self.to_html(path)
        webbrowser.open(written.resolve().as_uri())
        return written

    def _model(self, method: str) -> StandingModel:
        if self.biped is None:
            raise SettingError(
                "biped", None, f"{method}() needs the run's model; pass it as result.biped"
            )
        return self.biped

    @property
    def contact_lost(self) -> bool:
        """Whether the foot slipped or lifted (with the foot pinned, the GRF left the cone once)."""
        if self.foot_pinned:
            return bool(np.any(self.contact != "held"))
        return bool(np.any(np.isin(self.contact, ("lift-off", "overload"))))

    @property
    def max_slip(self) -> float:
        """Largest absolute slip of the run, m."""
        return float(np.max(np.abs(self.slip)))

    @property
    def success(self) -> bool:
        """Converged, the foot never lost contact, and slipped less than 1 mm."""
        return (
            self.outcome == "converged" and not self.contact_lost and self.max_slip < SLIP_TOLERANCE
        )

    @property
    def final_error(self) -> float:
        """‖x − x*‖ at the end."""
        return float(np.linalg.norm(state_error(self.x[-1], self.equilibrium)))

    def first_contact_loss_time(self) -> float | None:
        """Time of the first instant the contact was not held (None if never)."""
        lost = np.flatnonzero(self.contact != "held")
        return None if lost.size == 0 else float(self.t[lost[0]])

    @property
    def settling_time(self) -> float | None:
        """First time after which ‖x − x*‖ stays below 1e-2, s (None if never)."""
        return self.time_to_settle(SETTLING_TOLERANCE)

    def time_to_settle(self, tolerance: float) -> float | None:
        """First time after which ‖x − x*‖ stays below ``tolerance``, s (None if never)."""
        error = np.linalg.norm(state_error(self.x, self.equilibrium), axis=1)
        outside = np.flatnonzero(error >= tolerance)
        if outside.size == 0:
            return float(self.t[0])
        if outside[-1] + 1 >= self.t.size:
            return None
        return float(self.t[outside[-1] + 1])

    def __repr__(self) -> str:
        outcome = self.outcome + (f" ({self.fall_cause})" if self.fall_cause else "")
        return (
            f"<StabilizeResult {outcome}, {'success' if self.success else 'no success'},"
            f" {self.t[-1]:.3f} s simulated, {self.t.size} samples; .summary() for the table>"
        )

    def summary(self) -> str:
        """A short human-readable table of the run."""
        activations = ", ".join(f"{mode} {count}" for mode, count in self.log.activations.items())
        ddp = self.log.ddp_activations
        settle = self.settling_time
        outcome = self.outcome + (f" ({self.fall_cause})" if self.fall_cause else "")
        lines = [
            f"outcome: {outcome} ({'success' if self.success else 'no success'})",
            f"simulated {self.t[-1]:.3f} s in {self.wall_time:.2f} s of wall time",
            f"final error ||x - x*||: {self.final_error:.3e}",
            "time to settle (||x - x*|| < 1e-2): "
            + ("not reached" if settle is None else f"{settle:.3f} s"),
            f"minimum cone margin: {np.min(self.cone_margin):.3f} N",
        ]
        if not self.foot_pinned:
            lines.append(f"largest foot slip: {1e3 * self.max_slip:.3f} mm")
        lines += [
            f"activations: {activations}",
            f"switches: {len(self.log.switches)}; V(t_2i) decreasing (Theorem 4): "
            f"{self.log.theorem4_holds()}",
        ]
        if ddp:
            times = 1e3 * np.array([a.solve_time for a in ddp])
            iterations = np.array([a.iterations for a in ddp])
            lines.append(
                f"planner/DDP solves: {len(ddp)}, iterations median {np.median(iterations):.0f}"
                f" (max {iterations.max()}), time median {np.median(times):.2f} ms"
                f" (max {times.max():.2f} ms)"
            )
        lines.append(
            f"compute per step: median {1e6 * np.median(self.step_times):.1f} us, "
            f"p99 {1e6 * np.percentile(self.step_times, 99):.1f} us"
        )
        if self.events:
            lines.append("events: " + "; ".join(self.events[:5]))
        return "\n".join(lines)
