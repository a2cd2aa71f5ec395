"""Which instant of a run each animation frame shows: real time, slowed where things happen."""

from __future__ import annotations

import numpy as np

FRAMES_PER_SECOND = 30
SLOW_MOTION_SPAN = 1.0
"""s of simulated time played slowed down (from the start of a recovery)."""
SLOW_MOTION_FACTOR = 4.0
"""How many times slower than real time the slow-motion span plays."""


def simulated_time(
    playback: np.ndarray,
    slow_start: float = 0.0,
    slow_span: float = SLOW_MOTION_SPAN,
    factor: float = SLOW_MOTION_FACTOR,
) -> np.ndarray:
    """The simulated time shown at each playback time (s).

    Real time up to ``slow_start``, then ``slow_span`` of simulated time
    played ``factor`` times slower, then real time again.
    """
    playback = np.asarray(playback, dtype=float)
    slow_end = slow_start + slow_span * factor
    return np.where(
        playback < slow_start,
        playback,
        np.where(
            playback < slow_end,
            slow_start + (playback - slow_start) / factor,
            slow_start + slow_span + (playback - slow_end),
        ),
    )


def frame_times(
    duration: float,
    fps: int = FRAMES_PER_SECOND,
    slow_start: float = 0.0,
    slow_span: float = SLOW_MOTION_SPAN,
    factor: float = SLOW_MOTION_FACTOR,
) -> tuple[np.ndarray, dict]:
    """Simulated time of every frame of a run lasting ``duration`` s, and the slow window.

    Returns
    -------
    numpy.ndarray
        The simulated times, one per frame, within [0, duration].
    dict
        ``slow_from``, ``slow_until`` (playback s) and ``slow_factor``, for the page.
    """
    span = min(slow_span, max(duration - slow_start, 0.0))
    playback = np.arange(0.0, duration + span * (factor - 1.0) + 0.5 / fps, 1.0 / fps)
    times = simulated_time(playback, slow_start, span, factor)
    window = {
        "slow_from": slow_start,
        "slow_until": slow_start + span * factor,
        "slow_factor": factor,
    }
    return times[times <= duration + 1e-12], window
