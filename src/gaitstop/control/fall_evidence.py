"""Whether the falls a receding-horizon plan predicts are approaching or recede with it.

A one-iteration plan shows falls that are not there: a joint past its range
at the horizon's last node, where only the terminal LQR cost holds it, or a
ground strike near the end that the next replans push back as the horizon
moves on. A fall the plan cannot avoid stays where it is in time while the
horizon moves towards it. Measured on RABBIT's robust MPC over 200 post-impact
states of the design seeds 1 and 2 (none of the sweep's seed 0;
``scripts/results/fall_evidence_rabbit.md``): a fall shown by any single plan
was shown on 32 of the 73 runs that recover, a fall held for half the robot's
own time scale without receding on 3 of them, and on 4 of the 5 runs that
fall at the robust level and recover at the light one.

:class:`ApproachingFall` keeps that evidence: the predicted fall is
*approaching* once plans have shown a fall in every replan for a span
:attr:`ApproachingFall.span` (default T/2, T = √(ℓ/g),
:func:`~gaitstop.model.time_scale.time_scale`) and, over that span, its
predicted time has not moved later by more than the plan's resolution there
(the interval of the node where it is shown, and one control period).
"""

from __future__ import annotations

from collections import deque

from gaitstop.errors import SettingError
from gaitstop.numbers import is_real


class ApproachingFall:
    """The running evidence that a plan's predicted fall is approaching.

    Parameters
    ----------
    span : float
        How long, s, the plans must show a fall without it receding.
    period : float
        The control period, s: the resolution of a plan's start time.

    Attributes
    ----------
    span, period : float
    streak_start : float or None
        When the current run of replans that all show a fall began (None: the
        last replan showed none).
    """

    def __init__(self, span: float, period: float):
        if not (is_real(span) and span > 0.0):
            raise SettingError("span", span, "a finite time > 0 s")
        if not (is_real(period) and period > 0.0):
            raise SettingError("period", period, "a finite time > 0 s")
        self.span, self.period = float(span), float(period)
        self.reset()

    def reset(self) -> None:
        """Forget every plan seen (a new run)."""
        self.streak_start: float | None = None
        self._window: deque = deque()  # (judged at, predicted fall time) within the span

    def observe(self, t: float, fall: tuple[float, float] | None) -> bool:
        """Take the plan judged at t and say whether its fall is now approaching.

        Parameters
        ----------
        t : float
            When the plan was judged, s.
        fall : tuple of (float, float) or None
            (the time the plan predicts the fall at, s, the interval of the node that
            shows it, s), or None when the plan shows no fall.

        Returns
        -------
        bool
            True when plans have shown a fall at every judgement for at least
            :attr:`span` and none in that span predicted it earlier than this
            plan by more than the node interval and one period.
        """
        if fall is None:
            self.reset()
            return False
        at, interval = fall
        if self.streak_start is None:
            self.streak_start = t
        self._window.append((t, at))
        while self._window[0][0] < t - self.span:
            self._window.popleft()
        if t - self.streak_start < self.span:
            return False
        tolerance = interval + self.period
        return all(at - earlier <= tolerance for _, earlier in self._window)
