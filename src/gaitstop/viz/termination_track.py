"""A whole gait-termination run as one time series: walk, stopping step, standing.

:func:`termination_track` joins the walking samples of a
:class:`~gaitstop.termination.terminate.TerminationResult` (walker states, stance-foot
GRF) and its standing recovery (the legs-together model's run, from the
touchdown t_g on) into one :class:`TerminationTrack`: both legs and the
torso (:class:`~gaitstop.viz.skeleton.Skeleton`), the GRF, where the feet
are, what is active (the walking phase, then the standing controller) and
the cone margin, sample by sample, on one clock from the walk's start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.model.standing_model import state_error
from gaitstop.viz.skeleton import Skeleton, standing_skeleton, walker_skeleton


@dataclass(frozen=True)
class TerminationTrack:
    """A termination run sample by sample.

    Attributes
    ----------
    time : numpy.ndarray
        (N,) s from the walk's start.
    skeleton : Skeleton
    grf : numpy.ndarray
        (N, 2) (F_T, F_N) at the stance foot (both feet when standing), N.
    foot_x : numpy.ndarray
        (N,) forward world position of the stance foot, m.
    mode : numpy.ndarray
        (N,) str: "walk", "stop step", then the standing controller's mode.
    cone_margin : numpy.ndarray
        (N,) distance of the GRF inside the cone, N (negative: outside).
    standing_error : numpy.ndarray
        (N,) ‖x − x*‖ of the standing model; NaN while walking.
    impact_times : numpy.ndarray
        Times of the impacts (the stopping touchdown included), s.
    """

    time: np.ndarray
    skeleton: Skeleton
    grf: np.ndarray
    foot_x: np.ndarray
    mode: np.ndarray
    cone_margin: np.ndarray
    standing_error: np.ndarray
    impact_times: np.ndarray

    @property
    def walking(self) -> np.ndarray:
        """(N,) bool: the sample is before the hand-over (walking or the stopping step)."""
        return np.isnan(self.standing_error)


def termination_track(result) -> TerminationTrack:
    """One track from a termination run (its walking samples, then its standing ones)."""
    walker, biped, standing = result.walker, result.biped, result.standing
    cone = walker.friction_cone
    walking = walker_skeleton(
        walker, result.state, result.stance_foot_x, result.stance_is_first_leg
    )
    feet = float(result.stance_foot_x[-1])
    upright = standing_skeleton(biped, standing.x[1:], feet)
    count = standing.t.size - 1
    errors = np.linalg.norm(state_error(standing.x[1:], standing.equilibrium), axis=1)
    return TerminationTrack(
        time=np.concatenate([result.time, result.touchdown_time + standing.t[1:]]),
        skeleton=walking.concatenate(upright),
        grf=np.vstack([result.grf, standing.grf[1:]]),
        foot_x=np.concatenate([result.stance_foot_x, np.full(count, feet)]),
        mode=np.concatenate([result.phase.astype(object), standing.mode[1:].astype(object)]),
        cone_margin=np.concatenate(
            [[cone.margin(force) for force in result.grf], standing.cone_margin[1:]]
        ),
        standing_error=np.concatenate([np.full(result.time.size, np.nan), errors]),
        impact_times=np.array([time for time, kind, _ in result.events if kind in IMPACTS]),
    )


IMPACTS = ("impact", "touchdown")
"""Event kinds of a termination run that are impacts of a swing foot."""
