"""Benchmark the standing model's calls against the bare Pinocchio calls they wrap.

Writes scripts/results/bench_model.md (and .json): median microseconds per call
for dynamics, dynamics_derivatives, grf_affine, admissible_set and the symbolic
twin, for the 2-, 3- and 4-link chains, each beside the bare Pinocchio call
(or sequence of calls) it wraps, timed interleaved in the same process.

Usage: python scripts/bench_model.py [--blocks 30] [--calls 200]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
import pinocchio as pin

import gaitstop
from gaitstop.contact import admissible_set
from gaitstop.model.symbolic_twin import SymbolicTwin
from gaitstop.studies.results import results_directory

RESULTS = results_directory(__file__)
ROBOTS = {2: "acrobot", 3: "rabbit", 4: "chain4"}


def median_microseconds(function, blocks: int, calls: int) -> list[float]:
    """Per-call time of each block of ``calls`` calls, in µs."""
    times = []
    for _ in range(blocks):
        start = time.perf_counter_ns()
        for _ in range(calls):
            function()
        times.append((time.perf_counter_ns() - start) / calls / 1e3)
    return times


def cases(model, x, u):
    """(name, wrapper call, bare Pinocchio call) triples for one model."""
    pin_model, data = model.pin_model, model.pin_model.createData()
    n = model.n_links
    q, v = x[:n].copy(), x[n:].copy()
    tau = np.concatenate([[0.0], u])
    twin = SymbolicTwin(pin_model)
    acceleration = twin.functions["acceleration"]

    def bare_grf_affine():
        a = pin.aba(pin_model, data, q, v, np.zeros(n))
        pin.centerOfMass(pin_model, data, q, v, a)
        pin.jacobianCenterOfMass(pin_model, data, q)
        pin.computeMinverse(pin_model, data, q)

    return [
        ("dynamics", lambda: model.dynamics(x, u), lambda: pin.aba(pin_model, data, q, v, tau)),
        (
            "dynamics_derivatives",
            lambda: model.dynamics_derivatives(x, u),
            lambda: pin.computeABADerivatives(pin_model, data, q, v, tau),
        ),
        ("grf_affine", lambda: model.grf_affine(x), bare_grf_affine),
        ("admissible_set", lambda: admissible_set(model, x), bare_grf_affine),
        (
            "twin acceleration",
            lambda: acceleration(q, v, u),
            lambda: pin.aba(pin_model, data, q, v, tau),
        ),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=30)
    parser.add_argument("--calls", type=int, default=200)
    arguments = parser.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    for n_links, name in ROBOTS.items():
        model = gaitstop.load_biped(name)
        x = np.concatenate(
            [
                model.equilibrium[:n_links] + 0.2 * rng.standard_normal(n_links),
                rng.standard_normal(n_links),
            ]
        )
        u = 10.0 * rng.standard_normal(model.n_inputs)
        for label, wrapper, bare in cases(model, x, u):
            wrapper_times, bare_times = [], []
            for _ in range(arguments.blocks):
                wrapper_times += median_microseconds(wrapper, 1, arguments.calls)
                bare_times += median_microseconds(bare, 1, arguments.calls)
            w, b = float(np.median(wrapper_times)), float(np.median(bare_times))
            rows.append(
                {"n": n_links, "call": label, "gaitstop_us": w, "bare_us": b, "ratio": w / b}
            )
            print(f"N={n_links} {label:22s} {w:8.2f} us  bare {b:8.2f} us  ratio {w / b:5.2f}")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_model.json").write_text(json.dumps(rows, indent=2))
    lines = [
        "# bench_model: standing-model call times",
        "",
        "Command: `python scripts/bench_model.py "
        f"--blocks {arguments.blocks} --calls {arguments.calls}`",
        f"Machine: {platform.machine()}, {platform.python_implementation()} "
        f"{platform.python_version()}, pinocchio {pin.__version__}; medians of "
        f"{arguments.blocks} interleaved blocks of {arguments.calls} calls.",
        "",
        "Bare: the Pinocchio call(s) each wrapper makes (for grf_affine and",
        "admissible_set: aba + centerOfMass + jacobianCenterOfMass + computeMinverse;",
        "for the twin: pin.aba on the same state).",
        "",
        "| N | call | gaitstop (µs) | bare Pinocchio (µs) | ratio |",
        "|---|---|---:|---:|---:|",
    ]
    lines += [
        f"| {r['n']} | {r['call']} | {r['gaitstop_us']:.2f} | {r['bare_us']:.2f} "
        f"| {r['ratio']:.2f} |"
        for r in rows
    ]
    (RESULTS / "bench_model.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
