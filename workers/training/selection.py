"""Checkpoint selection: which of a run's policies ships, judged on validation episodes.

Why: the last policy of a run is one draw from a wandering trajectory. Session 11 measured it on
``rebar_tie_points``: seeds 0 and 1 at 1.536 M samples finished 0.990 / 0.981 of the evaluation grid, and the
same runs resumed to 3.072 M 0.934 / 0.801 (models/rebar_tie_points/NOTES.md). Which policy a user gets should
not depend on where the step budget happened to stop.

During training a **candidate** (policy, observation normaliser, discriminator) is written to
``ckpt/candidates/step_<N>/`` every ``every`` samples once ``start`` of the run is done, and the last policy is
always a candidate. After training every candidate is rolled out deterministically, as the executor runs it
(:class:`workers.skills.loader.Skill`), on the same **validation episodes**: the height range cut into
``bins`` equal bins, one height drawn uniformly inside each bin, ``episodes`` episodes per height with seeds
``seed + i``. The heights are drawn with ``seed``, which no training and no ``site-abs eval`` uses, so they are
not the evaluation's grid or random heights and the evaluation stays a held-out measurement.

The candidate that ships maximises, in this order: the lowest success rate over the bins (the bar is "every
height"), the mean success rate, then the later step.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from workers.errors import ConfigError

CANDIDATES = "candidates"


@dataclass(frozen=True)
class SelectionConfig:
    """When candidates are saved and how they are judged."""

    every: int = 65_536  # samples between candidates [1]
    start: float = 0.5  # share of the run's samples before the first candidate [1]
    bins: int = 16  # height bins of the skill's range, one validation height drawn in each [1]
    episodes: int = 8  # validation episodes per height [1]
    seed: int = 30_000_000  # validation heights and episode seeds (no training or eval seed) [1]

    def __post_init__(self) -> None:
        if self.every < 1:
            raise ConfigError(f"selection.every must be >= 1 sample, got {self.every}")
        if not 0.0 <= self.start <= 1.0:
            raise ConfigError(f"selection.start must be in [0, 1], got {self.start}")
        if not 1 <= self.bins <= 1000 or not 1 <= self.episodes <= 1000:
            raise ConfigError(f"selection.bins and selection.episodes must be in 1..1000, got {self.bins}, {self.episodes}")
        if self.seed < 0:
            raise ConfigError(f"selection.seed must be >= 0, got {self.seed}")

    def first_step(self, total: int) -> int:
        """The first sample count at which a candidate is kept."""
        return math.ceil(self.start * total)

    def heights(self, lo: float, hi: float) -> np.ndarray:
        """One validation height per bin of ``[lo, hi]``, drawn uniformly inside the bin with ``seed``."""
        rng = np.random.default_rng(self.seed)
        edges = np.linspace(lo, hi, self.bins + 1)
        return np.round(edges[:-1] + rng.random(self.bins) * np.diff(edges), 4)


@dataclass(frozen=True)
class CandidateScore:
    """One candidate on the validation episodes."""

    step: int  # samples trained when it was saved
    min_success: float  # lowest success rate over the validation heights [1]
    mean_success: float  # mean success rate [1]
    fall_rate: float  # share of episodes that ended in a fall [1]
    worst_height_m: float  # the validation height with the lowest success rate [m]

    def key(self) -> tuple[float, float, int]:
        return (self.min_success, self.mean_success, self.step)


def candidate_dir(root: Path, step: int) -> Path:
    return root / "ckpt" / CANDIDATES / f"step_{step:010d}"


def list_candidates(root: Path) -> list[tuple[int, Path]]:
    """Complete candidates (a policy file present) by step."""
    out = []
    for p in sorted((root / "ckpt" / CANDIDATES).glob("step_*")):
        if p.is_dir() and (p / "policy.safetensors").is_file() and (p / "obs_norm.safetensors").is_file():
            out.append((int(p.name.split("_")[1]), p))
    return out


def clear_candidates(root: Path) -> int:
    """Remove the candidates a previous run left in ``root/ckpt/candidates`` (a fresh run must not choose among
    another run's policies); only ``step_*`` and ``.tmp-cand-*`` folders the trainer writes are touched.
    Returns how many were removed."""
    base = root / "ckpt" / CANDIDATES
    if base.is_symlink() or not base.is_dir():
        return 0
    old = [p for p in base.iterdir() if p.is_dir() and not p.is_symlink() and p.name.startswith(("step_", ".tmp-cand-"))]
    for p in old:
        shutil.rmtree(p)
    return len(old)


def save_candidate(root: Path, step: int, save: Callable[[Path], list[str]]) -> Path:
    """Write a candidate with ``save(folder)`` under a temporary name, then rename it into place."""
    base = root / "ckpt" / CANDIDATES
    base.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".tmp-cand-", dir=base))
    save(tmp)
    final = candidate_dir(root, step)
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return final


def score_results(step: int, heights: np.ndarray, success: np.ndarray, fell: np.ndarray) -> CandidateScore:
    """``success`` / ``fell``: (heights, episodes) booleans."""
    per_h = success.mean(axis=1)
    k = int(np.argmin(per_h))
    return CandidateScore(step, float(per_h[k]), float(per_h.mean()), float(fell.mean()), float(heights[k]))


def choose(scores: list[CandidateScore]) -> CandidateScore:
    if not scores:
        raise ValueError("no candidates to choose from")
    return max(scores, key=CandidateScore.key)


def summary(cfg: SelectionConfig, heights: np.ndarray, scores: list[CandidateScore], chosen: CandidateScore,
            wall_s: float) -> dict[str, Any]:
    """What training.json records about the choice."""
    return {"config": asdict(cfg), "heights_m": [float(h) for h in heights], "chosen_step": chosen.step,
            "wall_s": round(wall_s, 1), "candidates": [asdict(s) for s in scores]}
