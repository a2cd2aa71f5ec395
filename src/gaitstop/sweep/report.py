"""The sweep's report: rates per controller and level, robustness, MuJoCo slip, figures.

Everything is computed from the results table alone, so a report can be
rebuilt from a committed CSV without rerunning anything.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from gaitstop.oracle.collocation import RECOVERABLE, UNKNOWN, UNRECOVERABLE, status_of
from gaitstop.sim.result import FALL_CAUSES
from gaitstop.sweep.cases import ORACLE, ORACLE_SHOOTING, ORACLES
from gaitstop.sweep.states import SLICE_SIDE


def _true(row: dict) -> bool:
    return str(row["success"]) == "True"


def _select(rows, **conditions) -> list[dict]:
    return [r for r in rows if all(str(r[k]) == str(v) for k, v in conditions.items())]


def _levels(rows) -> list[float]:
    return sorted({float(r["level"]) for r in rows})


def _rate(successes: int, total: int) -> str:
    return f"{successes}/{total} ({100.0 * successes / total:.0f}%)" if total else "–"


def _recoverable_states(rows) -> set:
    """The states either transcription found a verified plan for."""
    return {_state(r) for r in rows if r["controller"] in ORACLES and _true(r)}


def _verdicts(rows) -> dict[tuple, str]:
    """Each state's status over both transcriptions: recoverable if either found a plan,
    unrecoverable if either proved it at t = 0, else unknown."""
    statuses: dict[tuple, set] = {}
    for r in rows:
        if r["controller"] in ORACLES:
            statuses.setdefault(_state(r), set()).add(status_of(_true(r), r["note"]))
    return {
        state: next(s for s in (RECOVERABLE, UNRECOVERABLE, UNKNOWN) if s in found)
        for state, found in statuses.items()
    }


def _state(row) -> tuple:
    return (row["level"], row["index"], row["initial_torque"])


def level_table(rows: list[dict], initial_torque: str = "zero", family: str = "box") -> list[str]:
    """Markdown: per controller and level, infeasible starts, success, success on recoverable.

    ``family`` ``"push"``: the levels are push speeds (m/s per metre of height), both ways.
    """
    base = _select(
        rows, family=family, perturbation="nominal", plant="pinned", initial_torque=initial_torque
    )
    if not base:
        return ["(no runs)"]
    verdicts = _verdicts(base)
    recoverable = {state for state, status in verdicts.items() if status == RECOVERABLE}
    has_oracle = bool(verdicts)
    controllers = sorted({r["controller"] for r in base} - set(ORACLES))
    unit = "push (m/s per m)" if family == "push" else "level (rad/s)"
    lines = [
        f"| controller | {unit} | states | infeasible at t = 0 | success (of feasible) "
        + ("| oracle: recoverable | success on recoverable " if has_oracle else "")
        + f"| converged | fell: {' / '.join(FALL_CAUSES)} "
        + "| diverged | stalled | timeout |",
        "|---" * (10 + (2 if has_oracle else 0)) + "|",
    ]
    for controller in controllers:
        for level in _levels(base):
            runs = [r for r in _select(base, controller=controller) if float(r["level"]) == level]
            feasible = [r for r in runs if r["feasibility"] == "feasible"]
            outcomes = Counter(r["outcome"] for r in feasible)
            causes = Counter(r["fall_cause"] for r in feasible if r["outcome"] == "fell")
            cells = [
                controller,
                f"{level:g}",
                str(len(runs)),
                str(len(runs) - len(feasible)),
                _rate(sum(_true(r) for r in feasible), len(feasible)),
            ]
            if has_oracle:
                on = [r for r in feasible if _state(r) in recoverable]
                asked = [_state(r) for r in feasible if _state(r) in verdicts]
                cells += [
                    _rate(sum(verdicts[s] == RECOVERABLE for s in asked), len(asked)),
                    _rate(sum(_true(r) for r in on), len(on)),
                ]
            cells += [
                str(outcomes["converged"]),
                " / ".join(str(causes[c]) for c in FALL_CAUSES),
                str(outcomes["diverged"]),
                str(outcomes["stalled"]),
                str(outcomes["timeout"] + outcomes["error"]),
            ]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def oracle_table(rows: list[dict]) -> list[str]:
    """Markdown: per level, what the oracle found against what the controllers achieved.

    The oracle's verdict is both transcriptions' (:func:`_verdicts`). A state
    some controller recovered is recoverable whatever the oracle says: those
    the oracle missed measure its incompleteness. A state with no plan is
    "unknown" unless its start proves it unrecoverable
    (:data:`gaitstop.oracle.collocation.PROOFS`); the witnessed recoverable
    states are the oracle's plans and the controllers' recoveries together.
    """
    base = _select(
        rows, family="box", perturbation="nominal", plant="pinned", initial_torque="zero"
    )
    verdicts = _verdicts(base)
    if not verdicts:
        return ["(no oracle verdicts)"]
    recovered = {_state(r) for r in base if r["controller"] not in ORACLES and _true(r)}
    lines = [
        "| level (rad/s) | states asked | oracle: plan found | unknown (no plan) "
        "| unrecoverable (proved at t = 0) | recovered by a controller "
        "| recovered, oracle found none | plan found, no controller recovered "
        "| witnessed recoverable |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for level in _levels(base):
        states = [s for s in verdicts if float(s[0]) == level]
        found = {s for s in states if verdicts[s] == RECOVERABLE}
        proved = {s for s in states if verdicts[s] == UNRECOVERABLE}
        won = {s for s in states if s in recovered}
        unknown = len(states) - len(found) - len(proved)
        lines.append(
            f"| {level:g} | {len(states)} | {len(found)} | {unknown} "
            f"| {len(proved)} | {len(won)} | {len(won - found)} | {len(found - won)} "
            f"| {len(found | won)} |"
        )
    return lines


def transcription_table(rows: list[dict]) -> list[str]:
    """Markdown: per level, the two transcriptions' verdicts on the states both were asked.

    Where neither found a plan, the shooting search's starts (run to 1000
    iterations) say how IPOPT ended: "locally infeasible" at every start is
    evidence, not proof, that no plan exists.
    """
    base = _select(
        rows, family="box", perturbation="nominal", plant="pinned", initial_torque="zero"
    )
    found = {name: {} for name in ORACLES}
    notes = {}
    for r in base:
        if r["controller"] in ORACLES and r["feasibility"] == "feasible":
            found[r["controller"]][_state(r)] = _true(r)
            if r["controller"] == ORACLE_SHOOTING:
                notes[_state(r)] = r["note"]
    both = set(found[ORACLE]) & set(found[ORACLE_SHOOTING])
    if not both:
        return ["(no state asked of both transcriptions)"]
    lines = [
        "| level (rad/s) | asked both | both found a plan | collocation only | shooting only "
        "| neither | neither: shooting locally infeasible at every start |",
        "|---|---|---|---|---|---|---|",
    ]
    for level in _levels(base):
        states = [s for s in both if float(s[0]) == level]
        collocation = {s for s in states if found[ORACLE][s]}
        shooting = {s for s in states if found[ORACLE_SHOOTING][s]}
        neither = [s for s in states if s not in collocation | shooting]
        infeasible = sum(_every_start_infeasible(notes[s]) for s in neither)
        lines.append(
            f"| {level:g} | {len(states)} | {len(collocation & shooting)} "
            f"| {len(collocation - shooting)} | {len(shooting - collocation)} "
            f"| {len(neither)} | {infeasible} |"
        )
    return lines


def _every_start_infeasible(note: str) -> bool:
    """Whether an oracle note lists only "infeasible" outcomes for its starts."""
    if "(" not in note:
        return False
    start = note.index("(") + 1
    outcomes = note[start : note.index(")", start)].split(", ")
    return all(outcome == "infeasible" for outcome in outcomes)


def robustness_table(rows: list[dict]) -> list[str]:
    """Markdown: success per perturbation and controller on the states that carry perturbations.

    Each cell: successes of all perturbed runs, then how many of the states
    the controller recovered without the perturbation it still recovers with
    it ("kept").
    """
    pinned = _select(rows, family="box", plant="pinned")
    perturbed = {_state(r) for r in pinned if r["perturbation"] != "nominal"}
    if not perturbed:
        return ["(no perturbed runs)"]
    controllers = sorted({r["controller"] for r in pinned} - set(ORACLES))
    perturbations = list(dict.fromkeys(r["perturbation"] for r in pinned))
    lines = [
        "| perturbation | " + " | ".join(controllers) + " |",
        "|---" * (1 + len(controllers)) + "|",
    ]
    for perturbation in perturbations:
        cells = [perturbation]
        for controller in controllers:
            nominal = {
                _state(r)
                for r in _select(pinned, controller=controller, perturbation="nominal")
                if _state(r) in perturbed and _true(r)
            }
            runs = [
                r
                for r in _select(pinned, controller=controller, perturbation=perturbation)
                if _state(r) in perturbed and r["feasibility"] == "feasible"
            ]
            cell = _rate(sum(_true(r) for r in runs), len(runs))
            if perturbation != "nominal":
                kept = [r for r in runs if _state(r) in nominal]
                cell += "; kept " + _rate(sum(_true(r) for r in kept), len(kept))
            cells.append(cell)
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def pinned_successes_on_mujoco(rows: list[dict]) -> list[dict]:
    """The MuJoCo runs of cases that succeeded on the pinned foot (same everything else).

    The knife-edge stage runs pinned failures on MuJoCo too; those are counted
    by :func:`knife_edge_table`, not here.
    """
    succeeded = {
        (r["controller"], r["family"], r["perturbation"], r["initial_torque"], _state(r))
        for r in rows
        if r["plant"] == "pinned" and _true(r)
    }
    return [
        r
        for r in rows
        if r["plant"] == "mujoco"
        and r["feasibility"] == "feasible"
        and (r["controller"], r["family"], r["perturbation"], r["initial_torque"], _state(r))
        in succeeded
    ]


def mujoco_table(rows: list[dict]) -> list[str]:
    """Markdown: MuJoCo outcome and slip per controller, on the pinned successes."""
    runs = pinned_successes_on_mujoco(rows)
    if not runs:
        return ["(no MuJoCo runs)"]
    lines = [
        "| controller | runs | success (slip < 1 mm) | converged | slip median / p95 / max (mm) "
        "| fell |",
        "|---|---|---|---|---|---|",
    ]
    for controller in sorted({r["controller"] for r in runs}):
        chosen = _select(runs, controller=controller)
        slip = np.array([float(r["max_slip_mm"]) for r in chosen if r["max_slip_mm"] != ""])
        figures = (
            " / ".join(f"{v:.3g}" for v in np.percentile(slip, [50, 95, 100])) if slip.size else "–"
        )
        lines.append(
            f"| {controller} | {len(chosen)} | {_rate(sum(_true(r) for r in chosen), len(chosen))}"
            f" | {sum(r['outcome'] == 'converged' for r in chosen)} | {figures}"
            f" | {sum(r['outcome'] == 'fell' for r in chosen)} |"
        )
    return lines


def knife_edge_table(rows: list[dict]) -> list[str]:
    """Markdown: per controller, how many outcomes flip under a 1e-6 nudge of x0 or a plant.

    Pairs: each nominal pinned run from a box state against the same
    controller from its ``"nudged"`` twin (:data:`gaitstop.sweep.states.NUDGE`
    away), and against the same run on MuJoCo; a pair flips when one
    succeeds and the other does not.
    """
    nominal = _select(rows, perturbation="nominal", initial_torque="zero")
    pinned = {
        (r["controller"], _state(r)): _true(r)
        for r in _select(nominal, family="box", plant="pinned")
        if r["controller"] not in ORACLES and r["feasibility"] == "feasible"
    }
    nudged = {
        (r["controller"], _state(r)): _true(r)
        for r in _select(nominal, family="nudged", plant="pinned")
        if r["feasibility"] == "feasible"
    }
    mujoco = {
        (r["controller"], _state(r)): _true(r)
        for r in _select(nominal, family="box", plant="mujoco")
        if r["feasibility"] == "feasible"
    }
    if not nudged and not mujoco:
        return ["(no knife-edge runs)"]
    lines = [
        "| controller | nudged pairs | flips under the 1e-6 nudge | pinned/MuJoCo pairs "
        "| flips between the plants (success pinned only / MuJoCo only) |",
        "|---|---|---|---|---|",
    ]
    for controller in sorted({key[0] for key in pinned}):
        by_nudge = [k for k in nudged if k[0] == controller and k in pinned]
        by_plant = [k for k in mujoco if k[0] == controller and k in pinned]
        pinned_only = sum(pinned[k] and not mujoco[k] for k in by_plant)
        mujoco_only = sum(mujoco[k] and not pinned[k] for k in by_plant)
        lines.append(
            f"| {controller} | {len(by_nudge)} "
            f"| {_rate(sum(pinned[k] != nudged[k] for k in by_nudge), len(by_nudge))} "
            f"| {len(by_plant)} | {_rate(pinned_only + mujoco_only, len(by_plant))}"
            f" ({pinned_only} / {mujoco_only}) |"
        )
    return lines


def findings(rows: list[dict]) -> list[str]:
    """Sentences computed from the table: the rates a reader asks for first."""
    base = _select(
        rows, family="box", perturbation="nominal", plant="pinned", initial_torque="zero"
    )
    verdicts = _verdicts(base)
    recoverable = {state for state, status in verdicts.items() if status == RECOVERABLE}
    recovered = {_state(r) for r in base if r["controller"] not in ORACLES and _true(r)}
    witnessed_states = recoverable | recovered
    lines = []
    for controller in sorted({r["controller"] for r in base} - set(ORACLES)):
        runs = [r for r in _select(base, controller=controller) if r["feasibility"] == "feasible"]
        won = [r for r in runs if _true(r)]
        line = f"- {controller}: {_rate(len(won), len(runs))} of the feasible states"
        if verdicts:
            on = [r for r in runs if _state(r) in recoverable]
            line += f", {_rate(sum(_true(r) for r in on), len(on))} of the oracle-recoverable ones"
            witnessed = [r for r in runs if _state(r) in witnessed_states]
            line += (
                f", {_rate(sum(_true(r) for r in witnessed), len(witnessed))} of the witnessed "
                "recoverable ones (an oracle plan or any controller's recovery)"
            )
        settle = [float(r["settling_s"]) for r in won if r["settling_s"] != ""]
        if settle:
            line += f"; successes settle in {np.median(settle):.1f} s (median)"
        mujoco = {
            _state(r): _true(r)
            for r in _select(rows, controller=controller, plant="mujoco", perturbation="nominal")
        }
        held = [mujoco[_state(r)] for r in won if _state(r) in mujoco]
        if held:
            line += f"; in MuJoCo {_rate(sum(held), len(held))} of its pinned-foot successes hold"
        lines.append(line + ".")
    if verdicts:
        per_transcription = "; ".join(
            f"{label} {len(_recoverable_states(_select(base, controller=name)))}"
            for name, label in ((ORACLE, "collocation"), (ORACLE_SHOOTING, "shooting"))
            if _select(base, controller=name)
        )
        lines.append(
            f"- oracle: a plan for {len(recoverable)} of {len(verdicts)} states "
            f"({per_transcription}); of the "
            f"{len(recovered)} states some controller recovered it missed "
            f"{len(recovered - recoverable)}; {len(recoverable - recovered)} recoverable states "
            "no controller recovered."
        )
    return lines


def write_figures(rows: list[dict], directory: Path, stem: str) -> list[Path]:
    """Success against level, outcomes, first-failure times, success maps, MuJoCo slip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    base = _select(
        rows, family="box", perturbation="nominal", plant="pinned", initial_torque="zero"
    )
    paths = []
    controllers = sorted({r["controller"] for r in base})

    figure, (rate_axes, outcome_axes, time_axes) = plt.subplots(1, 3, figsize=(15, 4.2))
    levels = _levels(base)
    for controller in controllers:
        rates = []
        for level in levels:
            runs = [
                r
                for r in _select(base, controller=controller)
                if float(r["level"]) == level and r["feasibility"] == "feasible"
            ]
            rates.append(100.0 * np.mean([_true(r) for r in runs]) if runs else np.nan)
        label = {ORACLE: "oracle: collocation", ORACLE_SHOOTING: "oracle: shooting"}
        rate_axes.plot(levels, rates, "o-", label=label.get(controller, controller))
    rate_axes.set(xlabel="velocity level (rad/s)", ylabel="% of feasible states", ylim=(0, 100))
    rate_axes.set_title("success against velocity level")
    rate_axes.legend(fontsize=8)
    kinds = ["converged", *FALL_CAUSES, "diverged", "stalled", "timeout"]
    runners = [c for c in controllers if c not in ORACLES]
    width = 0.8 / max(len(runners), 1)
    for k, controller in enumerate(runners):
        feasible = [
            r for r in _select(base, controller=controller) if r["feasibility"] == "feasible"
        ]
        counts = Counter(
            r["fall_cause"] if r["outcome"] == "fell" else r["outcome"] for r in feasible
        )
        positions = np.arange(len(kinds)) + k * width
        outcome_axes.bar(positions, [counts[kind] for kind in kinds], width, label=controller)
        failures = [float(r["first_loss_s"]) for r in feasible if r["first_loss_s"] != ""]
        if failures:
            time_axes.hist(failures, bins=30, range=(0, 1.0), alpha=0.6, label=controller)
    outcome_axes.set_xticks(np.arange(len(kinds)) + 0.4 - width / 2, kinds, rotation=30)
    outcome_axes.set_title("outcomes (all levels)")
    outcome_axes.legend(fontsize=8)
    time_axes.set(xlabel="first contact loss (s)", ylabel="runs")
    time_axes.set_title("when the foot would slip or lift")
    time_axes.legend(fontsize=8)
    figure.tight_layout()
    paths.append(directory / f"{stem}_rates.png")
    figure.savefig(paths[-1], dpi=110)
    plt.close(figure)

    slices = _select(rows, family="slice", perturbation="nominal", plant="pinned")
    slice_controllers = sorted({r["controller"] for r in slices})
    if slices:
        figure, axes = plt.subplots(
            1, len(slice_controllers), figsize=(4.2 * len(slice_controllers), 4), squeeze=False
        )
        for axis, controller in zip(axes[0], slice_controllers):
            chosen = _select(slices, controller=controller)
            level = max(float(r["level"]) for r in chosen)
            grid = np.full((SLICE_SIDE, SLICE_SIDE), np.nan)
            for r in chosen:
                index = int(r["index"])
                value = 0.5 if r["feasibility"] != "feasible" else float(_true(r))
                grid[index // SLICE_SIDE, index % SLICE_SIDE] = value
            axis.imshow(
                grid,
                origin="lower",
                extent=(-level, level, -level, level),
                cmap="RdYlGn",
                vmin=0,
                vmax=1,
            )
            axis.set(xlabel="q̇0 (rad/s)", ylabel="q̇1 (rad/s)", title=controller)
        figure.suptitle("success map (green success, red failure, yellow infeasible start)")
        figure.tight_layout()
        paths.append(directory / f"{stem}_slice.png")
        figure.savefig(paths[-1], dpi=110)
        plt.close(figure)

    mujoco = [r for r in pinned_successes_on_mujoco(rows) if r["max_slip_mm"] != ""]
    if mujoco:
        figure, axis = plt.subplots(figsize=(5, 3.6))
        for controller in sorted({r["controller"] for r in mujoco}):
            slip = [
                max(float(r["max_slip_mm"]), 1e-4) for r in _select(mujoco, controller=controller)
            ]
            axis.hist(slip, bins=np.logspace(-4, 2, 25), alpha=0.6, label=controller)
        axis.axvline(1.0, color="k", linestyle="--", linewidth=0.8, label="1 mm")
        axis.set(xscale="log", xlabel="largest foot slip in MuJoCo (mm)", ylabel="runs")
        axis.legend(fontsize=8)
        figure.tight_layout()
        paths.append(directory / f"{stem}_mujoco_slip.png")
        figure.savefig(paths[-1], dpi=110)
        plt.close(figure)
    return paths


def write_report(rows: list[dict], path: Path, *, title: str, preamble: list[str]) -> Path:
    """Write the markdown report of ``rows`` (and its figures beside it) to ``path``."""
    path = Path(path)
    figures = write_figures(rows, path.parent / "figures", path.stem)
    errors = [r for r in rows if r["outcome"] == "error"]
    lines = [f"# {title}", "", *preamble, "", "## Findings", "", *findings(rows), ""]
    lines += ["## Success per controller and velocity level (nominal, pinned foot)", ""]
    lines += level_table(rows) + [""]
    if any(r["initial_torque"] == "balancing" for r in rows):
        lines += [
            "## Actuators already at K_B's first command at t = 0 (nominal, pinned foot)",
            "",
            *level_table(rows, "balancing"),
            "",
        ]
    for torque in sorted({r["initial_torque"] for r in _select(rows, family="push")}):
        lines += [
            f"## Push family: forward and backward, actuators {torque} (nominal, pinned foot)",
            "",
            *level_table(rows, torque, family="push"),
            "",
        ]
    lines += ["## Recoverability oracle against the controllers", ""]
    lines += oracle_table(rows) + [""]
    if any(r["controller"] == ORACLE_SHOOTING for r in rows):
        lines += ["## The oracle's two transcriptions", ""]
        lines += transcription_table(rows) + [""]
    lines += ["## Robustness (pinned foot)", ""] + robustness_table(rows) + [""]
    lines += ["## Independent MuJoCo plant (the pinned successes)", ""] + mujoco_table(rows)
    lines += [""]
    lines += ["## Knife edge: outcomes that flip", ""] + knife_edge_table(rows) + [""]
    if errors:
        lines += [f"## Errors ({len(errors)} runs)", ""]
        lines += [f"- `{r['key']}`: {r['note']}" for r in errors[:20]] + [""]
    lines += ["## Figures", ""]
    lines += [f"![{p.stem}](figures/{p.name})" for p in figures] + [""]
    path.write_text("\n".join(lines))
    return path
