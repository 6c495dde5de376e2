"""Which work heights a skill is evaluated at, and where its own evaluation says it works.

A skill declares the heights it was trained for (``env.height_range`` in ``training.json``). Its
evaluation covers all of them: a grid over the whole range (step ≤ :data:`GRID_STEP_M`, both ends
included) plus :data:`N_RANDOM` heights drawn uniformly from it with :data:`RANDOM_HEIGHT_SEED`, a
seed no training run uses (training seeds are small integers; the per-episode heights of training
come from those). The **validated ranges** are the runs of consecutive grid heights that each reached the
success bar (:func:`validated_ranges`); scenarios may only put the skill's areas inside one of them (checked
when a scenario is read). The **validated range** is the longest of them (:func:`validated_range`, the card's
headline; until session 11 it was the only one scenarios were held to, so a single height 2 episodes short
of the bar also shut out every passing height on its far side).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

#: Largest gap between evaluated grid heights [m].
GRID_STEP_M = 0.05
#: Random heights evaluated beside the grid.
N_RANDOM = 20
#: Seed of the random evaluation heights (not a training seed).
RANDOM_HEIGHT_SEED = 424_242
#: Success rate a height needs to count as working.
SUCCESS_BAR = 0.95


def height_grid(lo: float, hi: float, step: float = GRID_STEP_M) -> list[float]:
    """Evenly spaced heights from ``lo`` to ``hi`` [m], both included, no gap wider than ``step``."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo or step <= 0:
        raise ValueError(f"height_grid: need finite lo <= hi and step > 0, got {lo}, {hi}, {step}")
    n = max(1, math.ceil((hi - lo) / step - 1e-9))
    return [round(float(h), 6) for h in np.linspace(lo, hi, n + 1)] if hi > lo else [round(lo, 6)]


def random_heights(lo: float, hi: float, n: int = N_RANDOM, seed: int = RANDOM_HEIGHT_SEED) -> list[float]:
    """``n`` heights drawn uniformly from [lo, hi] [m] (rounded to 1 mm), sorted."""
    rng = np.random.default_rng(seed)
    return sorted(round(float(h), 3) for h in rng.uniform(lo, hi, size=n))


def evaluation_heights(lo: float, hi: float) -> tuple[list[float], list[float]]:
    """(grid, random) heights of a skill trained for [lo, hi]."""
    return height_grid(lo, hi), random_heights(lo, hi)


class ValidatedRange(NamedTuple):
    """Where a skill's own evaluation passed."""

    lo: float  # lowest height of the passing run [m]
    hi: float  # highest height of the passing run [m]
    bar: float  # success rate each height reached
    step: float  # largest gap between the evaluated heights of the run [m]
    failed: tuple[float, ...]  # evaluated grid heights below the bar


def _passing_runs(heights: Mapping[str, Mapping[str, Any]], bar: float,
                  grid: list[float] | None) -> tuple[list[list[float]], tuple[float, ...]]:
    """Runs of consecutive evaluated heights with success >= ``bar``, and the heights below it."""
    rows = sorted((float(k), float(v.get("success_rate") or 0.0)) for k, v in heights.items())
    if grid is not None:
        keep = {round(h, 2) for h in grid}
        rows = [r for r in rows if round(r[0], 2) in keep]
    runs: list[list[float]] = []
    cur: list[float] = []
    for h, s in rows:
        if s >= bar - 1e-12:
            cur.append(h)
        elif cur:
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    return runs, tuple(h for h, s in rows if s < bar - 1e-12)


def _as_range(run: list[float], bar: float, failed: tuple[float, ...]) -> ValidatedRange:
    return ValidatedRange(run[0], run[-1], bar, float(np.diff(run).max()) if len(run) > 1 else 0.0, failed)


def validated_ranges(heights: Mapping[str, Mapping[str, Any]], bar: float = SUCCESS_BAR,
                     grid: list[float] | None = None) -> tuple[ValidatedRange, ...]:
    """Every run of consecutive evaluated heights with success >= ``bar``, lowest first (empty: none passed).

    ``heights``: ``metrics.json``'s per-height table (``"0.10": {"success_rate": ...}``); ``grid``: the heights
    that count (default: all in the table).
    """
    runs, failed = _passing_runs(heights, bar, grid)
    return tuple(_as_range(r, bar, failed) for r in runs)


def validated_range(heights: Mapping[str, Mapping[str, Any]], bar: float = SUCCESS_BAR,
                    grid: list[float] | None = None) -> ValidatedRange | None:
    """The run of :func:`validated_ranges` with the most heights (the lowest of equally long ones; None: no
    height passed)."""
    runs, failed = _passing_runs(heights, bar, grid)
    if not runs:
        return None
    best = max(runs, key=len)  # max keeps the first of equally long runs
    return _as_range(best, bar, failed)
