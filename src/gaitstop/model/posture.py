"""Postures and up axes for ``load_biped``: named SRDF states, joint values, axis names."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from gaitstop.errors import SettingError

AXIS_NAMES = {"x": 0, "y": 1, "z": 2}


def srdf_candidates(urdf_path: Path | None) -> list[Path]:
    """SRDF files where a URDF's reference postures usually are.

    Beside the URDF and in a sibling ``srdf`` folder (the ROS description
    layout example-robot-data uses): ``<stem>.srdf`` first, then any ``*.srdf``.
    """
    if urdf_path is None:
        return []
    folders = [urdf_path.parent, urdf_path.parent.parent / "srdf"]
    found: list[Path] = []
    for folder in folders:
        preferred = folder / f"{urdf_path.stem}.srdf"
        found += [preferred] if preferred.is_file() else []
        found += (
            sorted(p for p in folder.glob("*.srdf") if p != preferred) if folder.is_dir() else []
        )
    return found


def srdf_posture(name: str, srdf_files: list[Path]) -> dict[str, float]:
    """The joint values of group state ``name`` in the first SRDF that defines it.

    Multi-valued entries (a floating base's pose) are skipped: the base is
    placed by the equilibrium, not by the posture.

    Raises
    ------
    SettingError
        No SRDF defines the state (the message lists the files searched and the
        states they define).
    """
    defined: dict[str, list[str]] = {}
    for path in srdf_files:
        try:
            root = ET.parse(path).getroot()
        except (ET.ParseError, OSError):
            continue
        states = root.findall("group_state")
        defined[path.name] = sorted({state.get("name", "") for state in states})
        for state in states:
            if state.get("name") != name:
                continue
            values = {}
            for joint in state.findall("joint"):
                numbers = joint.get("value", "").split()
                if len(numbers) == 1:
                    values[joint.get("name", "")] = float(numbers[0])
            return values
    searched = ", ".join(f"{file} {states}" for file, states in defined.items()) or "none found"
    raise SettingError(
        "posture", name, f"a group state of an SRDF (pass srdf=...); searched: {searched}"
    )


def resolve_posture(
    posture: str | Mapping[str, float] | None, srdf: Path | None, urdf_path: Path | None
) -> dict[str, float]:
    """Joint values from a posture given by SRDF state name or as joint values."""
    if posture is None:
        return {}
    if isinstance(posture, str):
        files = [srdf] if srdf is not None else srdf_candidates(urdf_path)
        return srdf_posture(posture, files)
    if not isinstance(posture, Mapping):
        raise SettingError("posture", posture, "an SRDF group state name or {joint: value}")
    values = {}
    for joint, value in posture.items():
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise SettingError(f"posture[{joint!r}]", value, "a finite number (rad or m)")
        values[str(joint)] = float(value)
    return values


def parse_up_axis(up_axis: str | np.ndarray | None) -> np.ndarray | None:
    """The up direction from "z", "-y", … or a 3-vector (None: +z)."""
    if up_axis is None:
        return None
    if isinstance(up_axis, str):
        text = up_axis.strip().lower()
        sign = -1.0 if text.startswith("-") else 1.0
        letter = text.lstrip("+-")
        if letter not in AXIS_NAMES:
            raise SettingError("up_axis", up_axis, "x, y or z with an optional sign, or a 3-vector")
        axis = np.zeros(3)
        axis[AXIS_NAMES[letter]] = sign
        return axis
    axis = np.asarray(up_axis, dtype=float)
    if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) == 0.0:
        raise SettingError("up_axis", up_axis, "a finite nonzero 3-vector or an axis name")
    return axis / np.linalg.norm(axis)
