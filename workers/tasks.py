"""Work-area logic shared by the skill env and the world: hands-in-area, progress, task reward (Eq. 2-5)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TaskRewardConfig:
    """Task reward of the rebar-tying paper (Eq. 2-5) and the mix with imitation (Eq. 1)."""

    w_task: float = 0.5  # ω^T, weight of the task reward in Eq. 1 (ω^T + ω^I = 1)
    w_root: float = 0.5  # w^r, weight of the root-approach term in Eq. 2
    w_hands: float = 0.5  # w^h, weight of the hands term in Eq. 2
    root_baseline_m: float = 3.0  # L for the root term [m]
    root_baseline_reward: float = 0.1  # r̂_L for the root term
    hand_baseline_m: float = 0.5  # L for the hands term [m]
    hand_baseline_reward: float = 0.1  # r̂_L for the hands term
    # Hand precision (our extension; 0 = the paper's reward exactly): a second, narrow hands kernel that
    # keeps pulling the hands toward the tie point once they are near it, where the L = 0.5 m term is flat.
    w_precision: float = 0.0  # weight of the precision term, added to Eq. 2 beside w^r and w^h
    precision_baseline_m: float = 0.1  # L for the precision term [m]
    precision_baseline_reward: float = 0.1  # r̂_L for the precision term

    def __post_init__(self) -> None:
        if not 0.0 <= self.w_task <= 1.0:
            raise ValueError(f"w_task must be in [0, 1] (ω^T + ω^I = 1), got {self.w_task}")
        if self.w_precision < 0.0:
            raise ValueError(f"w_precision must be >= 0, got {self.w_precision}")

    @property
    def w_imitation(self) -> float:
        """ω^I = 1 − ω^T."""
        return 1.0 - self.w_task

    @property
    def a_root(self) -> float:
        """a_r = −ln(r̂_L) / L² (Eq. 5) [1/m²]."""
        return -math.log(self.root_baseline_reward) / self.root_baseline_m**2

    @property
    def a_hand(self) -> float:
        """a_h = −ln(r̂_L) / L² (Eq. 5) [1/m²]."""
        return -math.log(self.hand_baseline_reward) / self.hand_baseline_m**2

    @property
    def a_precision(self) -> float:
        """Exponent of the precision kernel, the same form as Eq. 5 [1/m²]."""
        return -math.log(self.precision_baseline_reward) / self.precision_baseline_m**2


@dataclass(frozen=True)
class WorkArea:
    """A rebar-tying work area: an oriented box around the tie point."""

    center: tuple[float, float, float]  # tie point, world frame [m]
    half_size: tuple[float, float, float] = (0.12, 0.12, 0.10)  # half extents in the area frame [m]
    yaw: float = 0.0  # rotation of the area frame about z [rad]
    work_s: float = 3.0  # time with both hands inside needed to finish [s] (1 / tie rate)

    @property
    def height(self) -> float:
        return float(self.center[2])


def hands_in_area(hands: np.ndarray, area: WorkArea) -> bool:
    """True when both hands (2, 3) [m] are inside the work area (the paper's 'working' condition).

    A point is inside when its offset from the centre, turned into the area frame (yaw about z), is
    within the half extents on every axis. Scalar maths: this runs every control step of training.
    """
    c, s = math.cos(area.yaw), math.sin(area.yaw)
    cx, cy, cz = area.center
    hx, hy, hz = area.half_size
    for x, y, z in hands.tolist():
        dx, dy = x - cx, y - cy
        if abs(c * dx + s * dy) > hx or abs(-s * dx + c * dy) > hy or abs(z - cz) > hz:
            return False
    return True


def advance_progress(progress: float, working: bool, dt: float, area: WorkArea) -> float:
    """Progress in [0, 1] after ``dt`` seconds; it advances only while both hands are in the area."""
    if not working:
        return progress
    return min(1.0, progress + dt / area.work_s)


def task_reward_terms(
    root: np.ndarray, hands: np.ndarray, target: np.ndarray, finished: bool, cfg: TaskRewardConfig
) -> dict[str, float]:
    """Weighted task-reward terms (Eq. 1-4): ω^T·R^T split by name. They sum to ω^T·R^T.

    ``root`` (3,), ``hands`` (2, 3) and ``target`` (3,) are world positions [m]. ``task_precision`` is
    our narrow hands kernel (zero unless ``cfg.w_precision`` > 0), halved per hand like Eq. 3.
    """
    if finished:
        return {"task_root": 0.0, "task_hands": 0.0, "task_precision": 0.0, "task_done": cfg.w_task}
    # Scalar maths (this runs every control step of training); the same formulas as Eq. 3-4.
    tx, ty, tz = (float(v) for v in target)
    rx, ry, rz = (float(v) for v in root)
    r_root = math.exp(-cfg.a_root * ((tx - rx) ** 2 + (ty - ry) ** 2 + (tz - rz) ** 2)) / 2.0
    d2 = [(tx - x) ** 2 + (ty - y) ** 2 + (tz - z) ** 2 for x, y, z in np.asarray(hands).tolist()]
    r_hands = sum(math.exp(-cfg.a_hand * d) for d in d2) / 2.0
    r_precision = sum(math.exp(-cfg.a_precision * d) for d in d2) / 2.0 if cfg.w_precision else 0.0
    return {
        "task_root": cfg.w_task * cfg.w_root * r_root,
        "task_hands": cfg.w_task * cfg.w_hands * r_hands,
        "task_precision": cfg.w_task * cfg.w_precision * r_precision,
        "task_done": 0.0,
    }
