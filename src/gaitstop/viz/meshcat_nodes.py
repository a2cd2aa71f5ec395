"""Small meshcat helpers: transforms in the sagittal plane, and node properties.

The plane of motion is meshcat's x-z plane (x forward, z up); a point of it
is (forward, up). The property setters work on a live or recording
visualizer and on an animation frame alike.
"""

from __future__ import annotations

import meshcat.animation as animation
import numpy as np


def rotation_y(angle: float) -> np.ndarray:
    """A 4 × 4 rotation by ``angle`` (rad) about meshcat's y axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array(
        [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]]
    )


Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
"""Rotation taking a meshcat cylinder's axis (y) to the vertical (z)."""


def segment_transform(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Pose of a y-axis cylinder spanning the plane points ``start → end`` (x-z plane)."""
    direction = end - start
    transform = rotation_y(np.arctan2(direction[0], direction[1])) @ Y_TO_Z
    centre = 0.5 * (start + end)
    transform[:3, 3] = [centre[0], 0.0, centre[1]]
    return transform


def translation(position) -> np.ndarray:
    """A 4 × 4 transform moving by ``position`` (3,)."""
    transform = np.eye(4)
    transform[:3, 3] = position
    return transform


def set_scale(target, scale) -> None:
    """Scale a node, now or in an animation frame."""
    if isinstance(target, animation.AnimationFrameVisualizer):
        target.set_property("scale", "vector3", list(scale))
    else:
        target.set_property("scale", list(scale))


def set_visible(target, visible: bool) -> None:
    """Show or hide a node, now or in an animation frame."""
    if isinstance(target, animation.AnimationFrameVisualizer):
        target.set_property("visible", "boolean", bool(visible))
    else:
        target.set_property("visible", bool(visible))
