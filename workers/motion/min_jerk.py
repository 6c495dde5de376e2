"""Minimum-jerk timing: the smooth 0 → 1 profile every demonstrator phase moves its targets along."""

from __future__ import annotations

import numpy as np


def min_jerk(s: np.ndarray | float) -> np.ndarray:
    """Minimum-jerk profile 10s³ − 15s⁴ + 6s⁵ on s ∈ [0, 1] (clipped)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
