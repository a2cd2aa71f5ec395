"""When the self-graded MPC should leave the robust level: the falls its robust plans predict.

The self-graded MPC (``mpc-graded``) commands with the robust MPC and hands
command to the light one on evidence from the robust plans that holding the
robust cone ends in a fall (:mod:`gaitstop.control.graded_mpc`). This
measures that evidence on design states of RABBIT that no sweep uses
(post-impact states of seeds 1 and 2, 20 per velocity level; the committed
sweep draws seed 0), so the rule is chosen apart from the states it is
judged on. Per state, zero initial torque, pinned foot, 10 s at most:

- the robust MPC alone, with a shadow light MPC that plans beside it as the
  graded MPC's does but never takes command; every plan is recorded: the
  first fall it shows (:class:`~gaitstop.model.kinematic_falls.KinematicFalls`),
  its predicted time and node interval, and whether the shadow's plan shows
  one;
- the light MPC alone;
- the graded MPC as built (``make_controller(..., "mpc-graded")``).

From the recorded plans, the time each rule would first have handed command
to the light level: stop 40's (one plan showing a fall where the light
plan shows none) and the approaching fall
(:class:`~gaitstop.control.fall_evidence.ApproachingFall`) over spans of
T/4, T/2 (the default) and 3T/4, T = √(ℓ/g). A hand-over on a run the robust
MPC recovers is a false alarm (the run gives up the robust level's margins);
one on a run the robust MPC loses and the light one recovers is needed.
Writes ``fall_evidence_rabbit.md`` and ``.csv``.

Usage: python scripts/fall_evidence_study.py [--workers 2] [--limit N]
"""

from __future__ import annotations

import functools

import numpy as np

from gaitstop.control.fall_evidence import ApproachingFall
from gaitstop.control.graded_mpc import SelfGradedMPC
from gaitstop.model.loader import load_biped
from gaitstop.model.time_scale import time_scale
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.results import (
    run_cases,
    study_parser,
    write_study,
)
from gaitstop.sweep import evenly_spaced
from gaitstop.sweep.states import post_impact_state

ROBOT = "rabbit"
SEEDS = (1, 2)
LEVELS = (0.25, 0.5, 1.0, 1.5, 2.0)
STATES_PER_LEVEL = 20
DURATION = 10.0
ONE_PLAN = "one plan, light plan clear (stop 40)"
SPANS = {"approaching, T/4": 0.25, "approaching, T/2 (default)": 0.5, "approaching, 3T/4": 0.75}
RULES = (ONE_PLAN, *SPANS)


class _Witness(SelfGradedMPC):
    """The graded MPC's robust level with its shadow, recording every judged plan and never
    handing command over."""

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        super().reset(x0, torque0)
        self.judged: list[tuple] = []  # (t, (fall time, node interval) or None, light falls)

    def _judge(self, t: float) -> None:
        fall = self.predicted_fall()
        light = self.light.plan is not None and (
            self.falls.first_fall(self.light.planned_configurations()) is not None
        )
        if fall is not None:
            self._last_fall = t
        self.judged.append((t, None if fall is None else fall[0], light))


@functools.cache
def _setup():
    """The robot, the witness, the light MPC and the graded MPC, once per worker."""
    biped = load_biped(ROBOT)
    graded = make_controller(biped, "mpc-graded")
    return biped, _Witness(graded.robust, graded.light), graded.light, graded


def first_alarm(judged: list[tuple], rule: str, scale: float, period: float) -> float | None:
    """When ``rule`` would first have handed command to the light level over the judged
    plans (None: never)."""
    if rule == ONE_PLAN:
        return next((t for t, fall, light in judged if fall is not None and not light), None)
    evidence = ApproachingFall(SPANS[rule] * scale, period)
    return next((t for t, fall, _ in judged if evidence.observe(t, fall)), None)


def _run(biped, controller, x0):
    return simulate(
        biped,
        controller,
        x0,
        duration=DURATION,
        initial_torque=np.zeros(biped.n_inputs),
        stop_on_convergence=True,
    )


def run_case(state: tuple[int, float, int]) -> dict:
    """One design state: the three runs and each rule's first hand-over."""
    seed, level, index = state
    biped, witness, light, graded = _setup()
    x0 = post_impact_state(biped, level, index, seed=seed)
    robust_run = _run(biped, witness, x0)
    row = {
        "seed": seed,
        "level": level,
        "index": index,
        "robust": robust_run.success,
        "robust_outcome": robust_run.outcome
        + (f" ({robust_run.fall_cause})" if robust_run.fall_cause else ""),
        "light": _run(biped, light, x0).success,
    }
    graded_run = _run(biped, graded, x0)
    row.update(graded=graded_run.success, graded_switch=graded.switch_time)
    scale, period = time_scale(biped), witness.robust.period
    for rule in RULES:
        row[rule] = first_alarm(witness.judged, rule, scale, period)
    return row


def _median(values: list) -> str:
    return f"{np.median(values):.2f}" if values else "–"


def report(rows: list[dict], command: str, wall: float) -> str:
    """Markdown: per rule, the hand-overs on each kind of run; the graded MPC's outcomes."""
    keeps = [r for r in rows if r["robust"]]
    needs = [r for r in rows if not r["robust"] and r["light"]]
    neither = [r for r in rows if not r["robust"] and not r["light"]]
    lines = [
        "# When to leave the robust level: the falls the robust plans predict (RABBIT)",
        "",
        f"Command: `{command}` ({len(rows)} states, 3 runs each, in {wall:.0f} s of wall time "
        "on this shared 2-core machine). See the script's docstring for the protocol.",
        "",
        f"Of {len(rows)} design states (seeds {', '.join(map(str, SEEDS))}): the robust MPC "
        f"recovers {len(keeps)}, the light one {sum(r['light'] for r in rows)}; "
        f"{len(needs)} need the light level (the robust MPC falls, the light one recovers), "
        f"{len(neither)} neither recovers.",
        "",
        "Hand-overs each rule would make, from the robust run's own plans (the run before any "
        "hand-over is the same):",
        "",
        f"| rule | false alarms (of {len(keeps)} the robust MPC recovers) | needed (of "
        f"{len(needs)}) | median hand-over time of the needed ones, s | on runs neither "
        f"recovers (of {len(neither)}) |",
        "|---|---|---|---|---|",
    ]
    for rule in RULES:
        needed = [r[rule] for r in needs if r[rule] is not None]
        lines.append(
            f"| {rule} | {sum(r[rule] is not None for r in keeps)} | {len(needed)} | "
            f"{_median(needed)} | {sum(r[rule] is not None for r in neither)} |"
        )
    lines += [
        "",
        "The graded MPC as built (its default rule), in closed loop:",
        "",
        "| runs | states | graded recovers | handed over |",
        "|---|---|---|---|",
    ]
    for name, group in (
        ("the robust MPC recovers", keeps),
        ("need the light level", needs),
        ("neither recovers", neither),
    ):
        lines.append(
            f"| {name} | {len(group)} | {sum(r['graded'] for r in group)} | "
            f"{sum(r['graded_switch'] is not None for r in group)} |"
        )
    lines.append(
        f"| all | {len(rows)} | {sum(r['graded'] for r in rows)} | "
        f"{sum(r['graded_switch'] is not None for r in rows)} |"
    )
    return "\n".join(lines) + "\n"


def main() -> None:
    arguments = study_parser(__doc__).parse_args()
    states = [
        (seed, level, index)
        for seed in SEEDS
        for level in LEVELS
        for index in range(STATES_PER_LEVEL)
    ]
    rows, wall = run_cases(run_case, evenly_spaced(states, arguments.limit), arguments.workers)
    write_study(
        __file__,
        arguments,
        f"fall_evidence_{ROBOT}",
        rows,
        lambda command: report(rows, command, wall),
    )


if __name__ == "__main__":
    main()
