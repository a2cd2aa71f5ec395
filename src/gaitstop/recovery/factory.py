"""``make_controller``: every controller of gaitstop by name, behind the Controller protocol."""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections.abc import Callable

import numpy as np

from gaitstop.control.balancing import BalancingController
from gaitstop.control.balancing_only import BalancingOnly
from gaitstop.control.ddp_only import DDPOnly
from gaitstop.control.supervisor import SwitchingController, SwitchingSettings
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel, default_actuators
from gaitstop.model.standing_model import StandingModel, require_model

CONTROLLERS = (
    "mpc",
    "mpc-graded",
    "mpc-library",
    "mpc-oracle",
    "switching",
    "balancing",
    "ddp",
    "oracle",
)
"""Names accepted by :func:`make_controller`."""
FLAT_FOOT_CONTROLLERS = ("mpc",)
"""The controllers a flat-footed model runs (its ankle is actuated)."""
POINT_FOOT_DEFAULT = "mpc-graded"
"""The default controller on a point foot (:func:`default_controller`)."""
MPC_CONTROLLERS = ("mpc", "mpc-graded", "mpc-library", "mpc-oracle")
"""The controllers built from :class:`~gaitstop.control.mpc.MPCSettings`."""


def default_controller(biped: StandingModel) -> str:
    """The controller gaitstop runs unless told otherwise.

    ``"mpc-graded"`` on a point foot: on RABBIT's committed sweep it recovers
    75 of the 84 oracle-recoverable states against the single-level MPC's 73,
    keeps at least 22 of its 24 robustness successes under every goal
    perturbation as that MPC does (one fewer on μ 0.25, 23; one more at
    +10 % mass, under noise 1e-2 and under its latency), holds 74 of 75 on
    MuJoCo against 70 of 73 and flips 1 of 87 outcomes between the plants
    against 3 of 85 (``scripts/results/sweep_rabbit.md``). ``"mpc"`` on a flat foot, the
    one controller it runs (:data:`FLAT_FOOT_CONTROLLERS`).
    """
    return default_for_foot(require_model(biped).is_flat_footed)


def default_for_foot(flat_footed: bool) -> str:
    """:func:`default_controller`'s choice for a flat foot or a point foot."""
    return FLAT_FOOT_CONTROLLERS[0] if flat_footed else POINT_FOOT_DEFAULT


_DDP_ONLY_SETTINGS = ("horizon", "alpha", "max_iterations", "control_weight", "margin")


def _cached_library(biped: StandingModel):
    """The robot's cached library, or None with a warning naming the command that builds it."""
    from gaitstop.oracle.library import cached_library, library_path

    library = cached_library(biped)
    if library is None:
        warnings.warn(
            f"no recovery library for {biped.name} at {library_path(biped)}: the MPC starts "
            f"from the straight line (build it with `gaitstop library build --robot "
            f"{biped.name}`)",
            stacklevel=3,
        )
    return library


def _cached_light_library(biped: StandingModel):
    """The robot's cached light-level library, or None (the MPC runs at the robust level)."""
    from gaitstop.oracle.library import cached_library, light_plan_settings

    return cached_library(biped, light_plan_settings(biped))


def _graded_mpc(biped, actuators, period, settings, source: Callable):
    """The robust and the light MPC of ``settings``, the level and start plan of a run from
    ``source(robust settings, light settings)``, a level source."""
    from gaitstop.control.graded_mpc import GradedMPC, light_settings
    from gaitstop.control.mpc import MPCController

    robust = MPCController(biped, actuators, period, settings)
    light = MPCController(biped, actuators, period, light_settings(settings))
    return GradedMPC(robust, light, source(robust.settings, light.settings))


def _self_graded_mpc(biped, actuators, period, settings):
    """The robust and the light MPC of ``settings``, the level decided from their plans."""
    from gaitstop.control.graded_mpc import SelfGradedMPC, light_settings
    from gaitstop.control.mpc import MPCController

    robust = MPCController(biped, actuators, period, settings)
    return SelfGradedMPC(robust, MPCController(biped, actuators, period, light_settings(settings)))


def check_period(period: float) -> float:
    """``period`` as a float, or :class:`SettingError` unless it is finite and positive."""
    value = float(period)
    if not (np.isfinite(value) and value > 0.0):
        raise SettingError("period", period, "the control period must be finite and > 0 s")
    return value


def _unknown(name: str, given: dict, allowed) -> None:
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise SettingError(
            f"{name} settings", unknown, f"unknown; the {name} controller takes {sorted(allowed)}"
        )


def make_controller(
    biped: StandingModel,
    name: str,
    *,
    period: float = 1e-3,
    actuators: ActuatorModel | None = None,
    balancing: BalancingController | None = None,
    **settings,
):
    """A controller of ``biped`` by name, ready for :func:`gaitstop.simulate`.

    Parameters
    ----------
    biped : StandingModel
        The controller's model (a plant may simulate another).
    name : str
        ``"mpc"`` (receding-horizon compiled iLQR with a proxsuite safety
        filter, :class:`~gaitstop.control.mpc.MPCController`), ``"mpc-graded"``
        (the MPC at two margin levels, both planning: the light level takes
        over when the robust plan predicts a fall that the light plan avoids,
        decided on line, :class:`~gaitstop.control.graded_mpc.SelfGradedMPC`), ``"mpc-library"``
        (the MPC started from the nearest plan of the robot's cached recovery
        library, :mod:`gaitstop.oracle.library`; with the light level's library
        too, graded: the level of the nearest plan of either,
        :mod:`gaitstop.control.graded_mpc`), ``"mpc-oracle"`` (the MPC
        started from the oracle's plan from the very state, solved at reset,
        at two margin levels: the robust MPC when the oracle finds a plan
        inside its cone, else the light one, from the oracle's plan inside the
        light cone or the straight line, :mod:`gaitstop.control.graded_mpc`;
        not real time, the bound a library refined on line could reach),
        ``"switching"`` (the thesis's Algorithm 1 over K_B, K_G, K_D),
        ``"balancing"`` (K_B alone), ``"ddp"`` (one DDP to x*, then K_B) or
        ``"oracle"`` (at reset, the recoverability oracle's plan to x*,
        tracked by a time-varying LQR, then K_B; K_B alone without a plan).
    period : float
        Control period, s.
    actuators : ActuatorModel, optional
        The controller's actuator model; default 30/(s + 30) with the biped's limits.
    balancing : BalancingController, optional
        Reuse a built K_B (its construction compiles the symbolic twin).
    **settings
        Fields of :class:`~gaitstop.control.mpc.MPCSettings` for ``"mpc"`` and
        ``"mpc-library"``;
        fields of :class:`~gaitstop.control.supervisor.SwitchingSettings` for
        ``"switching"`` (both on top of the robot's own defaults, ``for_robot``);
        ``horizon``, ``alpha``, ``max_iterations``,
        ``control_weight``, ``margin`` for ``"ddp"``; fields of
        :class:`~gaitstop.oracle.collocation.OracleSettings` for ``"oracle"``;
        none for ``"balancing"``.

    Returns
    -------
    Controller
        An object honouring :class:`gaitstop.protocols.Controller`.

    Raises
    ------
    SettingError
        An unknown name or setting, or a period that is not positive
        (``"mpc-library"`` for a robot whose library is not in the cache warns
        and starts from the straight line).
    """
    biped = require_model(biped)
    if name not in CONTROLLERS:
        raise SettingError("controller", name, f"choose from {CONTROLLERS}")
    period = check_period(period)
    if biped.is_flat_footed and name not in FLAT_FOOT_CONTROLLERS:
        raise SettingError(
            "controller",
            name,
            f"one of {FLAT_FOOT_CONTROLLERS} for a flat-footed model (the thesis's controllers"
            " and the recoverability oracle assume an unactuated point foot)",
        )
    actuators = actuators or default_actuators(biped)
    if name in MPC_CONTROLLERS:
        from gaitstop.control.mpc import MPCController, MPCSettings

        _unknown(name, settings, [f.name for f in dataclasses.fields(MPCSettings)])
        from gaitstop.oracle.library import LibraryLevels, OracleLevels

        chosen = MPCSettings.for_robot(biped, actuators.bandwidth, **settings)
        if name == "mpc-graded":  # the level decided on line from both levels' plans
            return _self_graded_mpc(biped, actuators, period, chosen)
        if name == "mpc-oracle":  # the oracle inside each level's cone at reset
            levels = functools.partial(OracleLevels, biped)
            return _graded_mpc(biped, actuators, period, chosen, levels)
        library = _cached_library(biped) if name == "mpc-library" else None
        light = _cached_light_library(biped) if library is not None else None
        if light is not None:  # the nearest plan of either library (built for these levels)

            def nearest(robust: MPCSettings, lighter: MPCSettings) -> LibraryLevels:
                return LibraryLevels(library, light)

            return _graded_mpc(biped, actuators, period, chosen, nearest)
        return MPCController(biped, actuators, period, chosen, library=library)
    if balancing is not None and balancing.biped is not biped:
        raise SettingError(
            "balancing", balancing.biped.name, f"K_B was built for another model than {biped.name}"
        )
    balancing = balancing or BalancingController(biped)
    if name == "balancing":
        _unknown(name, settings, ())
        return BalancingOnly(balancing, actuators, period)
    if name == "switching":
        _unknown(name, settings, [f.name for f in dataclasses.fields(SwitchingSettings)])
        return SwitchingController(
            biped, actuators, period, SwitchingSettings.for_robot(biped, **settings), balancing
        )
    if name == "oracle":
        from gaitstop.oracle import OracleController, OracleSettings

        _unknown(name, settings, [f.name for f in dataclasses.fields(OracleSettings)])
        return OracleController(biped, OracleSettings(**settings), actuators, period, balancing)
    _unknown(name, settings, _DDP_ONLY_SETTINGS)
    return DDPOnly(biped, actuators, period, balancing, **settings)
