"""Which work height a training episode of a tying skill gets.

``uniform`` draws it uniformly from the spec's ``height_range`` (what every skill trained with before
session 11). ``adaptive`` splits the range into bins of ``bin_m`` and draws a bin with probability

    p_k = u / K + (1 − u) · f_k / Σ_j f_j,

where f_k is an exponential moving average of the failure rate of the episodes that ended in bin k (every
bin starts at 0.5, i.e. unknown) and u = ``uniform_share`` keeps every height in training; the height is then
uniform inside the bin. The heights a run does worst at are practised most: session 10's three seeds of
``rebar_tie_points`` each failed in a different band (slab, 0.3–0.45 m, the top of the wall) while doing well
everywhere else (models/rebar_tie_points/NOTES.md).

One :class:`AdaptiveHeights` is shared by all envs of a training run (one process): the envs draw from it at
reset and report each finished episode with :meth:`AdaptiveHeights.record`.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Literal

import numpy as np

from workers.errors import ConfigError


@dataclass(frozen=True)
class HeightSamplingConfig:
    """How training episodes draw their work height."""

    mode: Literal["uniform", "adaptive"] = "uniform"
    bin_m: float = 0.05  # adaptive: bin width [m]
    uniform_share: float = 0.5  # adaptive: share u of draws spread evenly over the bins [1]
    ema: float = 0.05  # adaptive: weight of one finished episode in its bin's failure average [1]

    def __post_init__(self) -> None:
        if self.mode not in ("uniform", "adaptive"):
            raise ConfigError(f"height_sampling.mode must be 'uniform' or 'adaptive', got {self.mode!r}")
        if not 0.0 < self.bin_m <= 3.0:
            raise ConfigError(f"height_sampling.bin_m must be in (0, 3] m, got {self.bin_m}")
        if not 0.0 <= self.uniform_share <= 1.0:
            raise ConfigError(f"height_sampling.uniform_share must be in [0, 1], got {self.uniform_share}")
        if not 0.0 < self.ema <= 1.0:
            raise ConfigError(f"height_sampling.ema must be in (0, 1], got {self.ema}")


class AdaptiveHeights:
    """Failure-weighted height bins over ``[lo, hi]`` (see the module docstring); thread-safe."""

    def __init__(self, lo: float, hi: float, cfg: HeightSamplingConfig) -> None:
        if hi < lo:
            raise ConfigError(f"height range [{lo}, {hi}]: the low end is above the high end")
        self.lo, self.hi, self.cfg = float(lo), float(hi), cfg
        self.n_bins = max(1, math.ceil((hi - lo) / cfg.bin_m - 1e-9))
        self.fail = np.full(self.n_bins, 0.5)
        self.episodes = np.zeros(self.n_bins, dtype=np.int64)
        self._lock = threading.Lock()

    def bin_of(self, height: float) -> int:
        k = int((height - self.lo) / self.cfg.bin_m) if self.hi > self.lo else 0
        return min(max(k, 0), self.n_bins - 1)

    def probabilities(self) -> np.ndarray:
        """The bins' draw probabilities now, (n_bins,)."""
        with self._lock:
            f = self.fail.copy()
        u = self.cfg.uniform_share
        total = float(f.sum())
        weighted = f / total if total > 1e-12 else np.full(self.n_bins, 1.0 / self.n_bins)
        return u / self.n_bins + (1.0 - u) * weighted

    def draw(self, rng: np.random.Generator) -> float:
        """A work height [m]: a bin by :meth:`probabilities`, then uniform inside it."""
        k = int(rng.choice(self.n_bins, p=self.probabilities()))
        a = self.lo + k * self.cfg.bin_m
        b = min(self.hi, a + self.cfg.bin_m)
        return float(rng.uniform(a, b))

    def record(self, height: float, success: bool) -> None:
        """One finished training episode at ``height``."""
        k = self.bin_of(height)
        w = self.cfg.ema
        with self._lock:
            self.fail[k] = (1.0 - w) * self.fail[k] + w * (0.0 if success else 1.0)
            self.episodes[k] += 1

    def restore(self, summary: dict[str, list[float]]) -> None:
        """Take the bins' state back from a :meth:`summary` (a resumed run); the bins must match."""
        if len(summary.get("fail", [])) != self.n_bins:
            raise ConfigError(f"height sampler: a checkpoint with {len(summary.get('fail', []))} bins cannot resume "
                              f"a run with {self.n_bins}; keep height_range and height_sampling.bin_m as they were")
        with self._lock:
            self.fail[:] = summary["fail"]
            self.episodes[:] = summary["episodes"]

    def summary(self) -> dict[str, list[float]]:
        """Per bin: its low edge [m], failure average, episodes so far and draw probability (for logs)."""
        p = self.probabilities()
        with self._lock:
            return {"low_m": [round(self.lo + k * self.cfg.bin_m, 4) for k in range(self.n_bins)],
                    "fail": [round(float(v), 4) for v in self.fail],
                    "episodes": [int(v) for v in self.episodes],
                    "p": [round(float(v), 4) for v in p]}
