"""What the planar reduction of a URDF kept, locked and merged, in words."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ReductionReport:
    """How a URDF tree became the standing chain.

    Attributes
    ----------
    stance_foot, swing_foot : str
        The feet (``swing_foot`` None for a chain on one foot).
    sagittal_axis : numpy.ndarray
        The axis the kept joints turn about, in the URDF's root frame turned upright.
    kept : tuple of (str, str or None)
        Per actuated chain joint, from the foot up: the stance-leg joint and the
        swing-leg joint merged with it.
    locked : dict of str to str
        Every locked joint with its reason.
    merged : tuple of tuple of str
        Per chain link, from the foot up, the URDF links it is made of.
    posture : dict of str to float
        The joint values the robot is posed at (only those that are not zero).
    posture_zeroed : dict of str to float
        Values of the requested posture set to zero because they would turn
        the legs out of the sagittal plane (e.g. a hip abduction).
    posture_adjusted : dict of str to float
        Chain joints moved from the requested posture (rad, in the chain's
        angles) because standing upright in it put part of the robot below
        the ground or a joint at its range's end
        (:mod:`gaitstop.model.posture_search`).
    """

    stance_foot: str
    swing_foot: str | None
    sagittal_axis: np.ndarray
    kept: tuple[tuple[str, str | None], ...]
    locked: dict[str, str]
    merged: tuple[tuple[str, ...], ...]
    posture: dict[str, float] = field(default_factory=dict)
    posture_zeroed: dict[str, float] = field(default_factory=dict)
    posture_adjusted: dict[str, float] = field(default_factory=dict)

    def summary(self) -> str:
        """The report as a few lines of text."""
        feet = self.stance_foot + (f" (swing foot {self.swing_foot})" if self.swing_foot else "")
        kept = ", ".join(stance + (f" + {swing}" if swing else "") for stance, swing in self.kept)
        reasons: dict[str, list[str]] = {}
        for joint, reason in sorted(self.locked.items()):
            reasons.setdefault(reason, []).append(joint)
        lines = [
            f"stance foot {feet}; sagittal axis {np.round(self.sagittal_axis, 4).tolist()}",
            f"kept joints (foot up): {kept or 'none'}",
        ]
        lines += [
            f"locked, {reason} ({len(joints)}): {', '.join(joints)}"
            for reason, joints in reasons.items()
        ]
        lines += [f"link {index}: {', '.join(links)}" for index, links in enumerate(self.merged)]
        if self.posture:
            lines.append(
                "posture: "
                + ", ".join(f"{name} {value:.4g}" for name, value in sorted(self.posture.items()))
            )
        if self.posture_zeroed:
            lines.append(
                "posture values set to 0 to keep the legs in the sagittal plane: "
                + ", ".join(f"{name} {value:.4g}" for name, value in self.posture_zeroed.items())
            )
        if self.posture_adjusted:
            lines.append(
                "posture moved off the ground or the joints' stops (chain angles, rad): "
                + ", ".join(f"{name} {value:+.4g}" for name, value in self.posture_adjusted.items())
            )
        return "\n".join(lines)
