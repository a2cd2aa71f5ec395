"""Helpers shared by the tests: the one derivative checker and seeded random states."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPOSITORY = Path(__file__).resolve().parents[1]
"""The checkout's root (tests/ is one level below it)."""

ROBOT_NAMES = ("acrobot", "rabbit", "chain4", "rabbit5", "bolt")

WALK_STOP_STAND = "gaitstop.terminate("
"""What marks the README's walk → stop → stand example: tests/termination/test_late_stop.py
runs that block (its one run is what every late-stop test checks), tests/test_readme.py the rest."""


def readme_python_blocks() -> list[str]:
    """The README's Python examples, in order."""
    text = (REPOSITORY / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, re.S)


def run_readme_blocks(blocks: list[str], namespace: dict) -> dict:
    """Execute README blocks as written in one namespace (each needs the earlier ones' names)."""
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102 - the README's own code
    return namespace


def finite_difference_jacobian(
    function: Callable[[np.ndarray], np.ndarray], point: np.ndarray, step: float = 1e-6
) -> np.ndarray:
    """Central-difference Jacobian of ``function`` at ``point`` (rows: outputs)."""
    point = np.asarray(point, dtype=float)
    columns = []
    for index in range(point.size):
        offset = np.zeros_like(point)
        offset[index] = step
        columns.append(
            (np.asarray(function(point + offset)) - np.asarray(function(point - offset)))
            / (2 * step)
        )
    return np.stack(columns, axis=-1)


def assert_jacobian_matches(
    function: Callable[[np.ndarray], np.ndarray],
    jacobian: np.ndarray,
    point: np.ndarray,
    tolerance: float = 1e-5,
) -> None:
    """Assert an analytic Jacobian equals the central difference, relative to its scale."""
    numeric = finite_difference_jacobian(function, point)
    scale = max(1.0, float(np.abs(numeric).max()))
    error = float(np.abs(jacobian - numeric).max())
    assert error <= tolerance * scale, f"Jacobian error {error:.3e} (scale {scale:.3e})"


def random_states(model, count: int, seed: int, speed: float = 2.0) -> np.ndarray:
    """``count`` states with angles in (−π, π] and velocities of scale ``speed`` rad/s."""
    rng = np.random.default_rng(seed)
    n = model.n_links
    angles = rng.uniform(-np.pi, np.pi, size=(count, n))
    velocities = speed * rng.standard_normal(size=(count, n))
    return np.hstack([angles, velocities])


def random_torques(model, count: int, seed: int) -> np.ndarray:
    """``count`` torque vectors within the model's limits (or ±50 N m where unlimited)."""
    rng = np.random.default_rng(seed)
    limits = np.where(np.isfinite(model.torque_limits), model.torque_limits, 50.0)
    limits = np.minimum(limits, 50.0 * model.total_mass / 32.0)
    return rng.uniform(-1.0, 1.0, size=(count, model.n_inputs)) * limits
