"""What counts as a number in a setting: a real number, not a bool, not text."""

from __future__ import annotations

import numpy as np


def is_real(value) -> bool:
    """Whether ``value`` is a real number (int, float, numpy), not a bool or a digit string."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
