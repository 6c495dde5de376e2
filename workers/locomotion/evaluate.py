"""Evaluate a learned walk on random courses: success, falls, speed, foot slip, lateral deviation, style.

Courses come from ``np.random.default_rng(seed + k)`` for k < episodes (seeds far from training's
``seed + 1000·env`` streams). Per course: reached (within ``goal_m`` of the goal and stood still, no fall),
fell, speed = path length / time to first reach the goal, every control step's distance from the path
polyline, and each foot's slip per stance (planar travel of the sole site while it stays within
``stance_z`` of the floor for at least ``min_stance_steps`` control steps).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from workers.locomotion.course import random_course
from workers.locomotion.path_track import polyline_distance
from workers.locomotion.walk_env import WalkEnv

Policy = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class EvalConfig:
    """How the walk is evaluated."""

    episodes: int = 200  # random courses
    seed: int = 5_000_000  # first course seed
    goal_m: float = 0.3  # success radius [m]
    stance_z: float = 0.02  # sole-site height counted as on the floor [m]
    min_stance_steps: int = 3  # shortest stance counted [control steps]


@dataclass
class CourseResult:
    """One course."""

    seed: int
    length_m: float
    waypoints: int
    reached: bool
    fell: bool
    time_s: float  # episode duration [s]
    reach_time_s: float  # time when first within goal_m of the goal [s]; NaN if never
    speed_mps: float  # length / reach time [m/s]; NaN if not reached
    lateral_max_m: float
    lateral: list[float] = field(default_factory=list, repr=False)  # per control step [m]
    slips: list[float] = field(default_factory=list, repr=False)  # per stance [m]


@dataclass(frozen=True)
class WalkEvaluation:
    """Aggregates over all courses (the bars of issue #14)."""

    courses: int
    success_rate: float
    fall_rate: float
    median_speed_mps: float
    median_foot_slip_m: float
    lateral_p95_m: float  # 95th percentile over all control steps of all courses
    lateral_course_max_p95_m: float  # 95th percentile of each course's largest deviation
    stances: int

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def run_course(env: WalkEnv, policy: Policy, seed: int, cfg: EvalConfig) -> CourseResult:
    """Roll ``policy`` (deterministic) over the course drawn from ``seed``."""
    course = random_course(np.random.default_rng(seed), env.cfg.course.evaluation())
    obs, _ = env.reset(seed=seed, options={"course": course, "rsi": False})
    feet = [env.idx.sites["foot_l"], env.idx.sites["foot_r"]]
    stance_start: list[np.ndarray | None] = [None, None]
    stance_last = [np.zeros(2), np.zeros(2)]
    stance_len = [0, 0]
    slips: list[float] = []
    lateral: list[float] = []
    reach_t = math.nan
    done = False
    info: dict[str, Any] = {}
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs[None])[0])
        done = term or trunc
        xy, _ = env.root_xy_yaw()
        lateral.append(polyline_distance(course.points, xy))
        if math.isnan(reach_t) and info["goal_dist"] < cfg.goal_m and info["s"] > course.length - cfg.goal_m - 0.3:
            reach_t = info["t"]
        for k, site in enumerate(feet):
            p = env.data.site_xpos[site]
            if p[2] < cfg.stance_z:
                if stance_start[k] is None:
                    stance_start[k], stance_len[k] = p[:2].copy(), 0
                stance_len[k] += 1
                stance_last[k] = p[:2].copy()
            elif (start := stance_start[k]) is not None:
                last = stance_last[k]
                if stance_len[k] >= cfg.min_stance_steps and last is not None:
                    slips.append(float(np.hypot(*(last - start))))
                stance_start[k] = None
    fell = bool(info.get("fallen", False))
    reached = bool(info.get("is_success", False))
    return CourseResult(seed, course.length, len(course.points) - 1, reached, fell, float(info["t"]), reach_t,
                        course.length / reach_t if reached and reach_t > 0 else math.nan,
                        max(lateral) if lateral else math.nan, lateral, slips)


def evaluate(env: WalkEnv, policy: Policy, cfg: EvalConfig | None = None) -> tuple[WalkEvaluation, list[CourseResult]]:
    """Run ``cfg.episodes`` courses and aggregate."""
    cfg = cfg or EvalConfig()
    results = [run_course(env, policy, cfg.seed + k, cfg) for k in range(cfg.episodes)]
    lat = np.concatenate([r.lateral for r in results]) if results else np.zeros(0)
    slips = np.concatenate([r.slips for r in results]) if results else np.zeros(0)
    speeds = np.array([r.speed_mps for r in results if r.reached])
    ev = WalkEvaluation(
        courses=len(results),
        success_rate=float(np.mean([r.reached for r in results])),
        fall_rate=float(np.mean([r.fell for r in results])),
        median_speed_mps=float(np.median(speeds)) if speeds.size else math.nan,
        median_foot_slip_m=float(np.median(slips)) if slips.size else math.nan,
        lateral_p95_m=float(np.percentile(lat, 95)) if lat.size else math.nan,
        lateral_course_max_p95_m=float(np.percentile([r.lateral_max_m for r in results], 95)),
        stances=int(slips.size),
    )
    return ev, results
