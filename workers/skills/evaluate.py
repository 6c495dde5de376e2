"""Evaluate a trained skill: success, completion time, hand-to-tie distance per height; statistics."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import mannwhitneyu

from workers.motion.retarget import bend_phases
from workers.skill_env import SkillEnv

Policy = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class EpisodeResult:
    """One evaluation episode."""

    height: float  # work height [m]
    seed: int  # episode seed
    success: bool  # work area finished, upright at the end, no fall
    fell: bool  # terminated by a fall
    finished: bool  # progress reached 100 %
    completion_s: float  # time until the area was finished [s] (NaN if never)
    min_hand_dist_m: float  # min over time of the farther hand's distance to the tie point [m]
    steps: int  # policy steps
    tie_hand_dist_m: float = float("nan")  # median farther-hand distance while tying (0 < progress < 1) [m]
    effort_nm: float = float("nan")  # RMS over steps and actuators of the joint torque [N·m]
    jerk: float = float("nan")  # RMS over steps and joints of the joint jerk (3rd difference / dt³) [rad/s³]
    lower_s: float = float("nan")  # from the start until both hands are first in the work area [s]
    rise_s: float = float("nan")  # from the area's finish until the root is back at 95 % of standing height [s]
    # The lowering and the rise as the real bends' phases are measured (workers.motion.retarget.bends.bend_phases
    # on the root height: lowering from the last standing frame, within 10 % of the drop below the top, to the
    # first frame within 15 % of the drop above the lowest point; the rise back up to standing); NaN after a fall
    # or when the root does not go down once [s].
    lower_posture_s: float = float("nan")
    rise_posture_s: float = float("nan")
    ties: int = 0  # tie mode: tie points in the episode (0 = one-point area)
    ties_done: int = 0  # tie mode: tie points tied (each within the reach tolerance of the tool hand)
    tie_s: tuple[float, ...] = ()  # tie mode: time from one finished tie to the next (reach + cycle) [s]
    reach_s: tuple[float, ...] = ()  # tie mode: the same minus the tool's cycle (moving to the next point) [s]
    tool_min_dist_m: tuple[float, ...] = ()  # tie mode: closest approach of the tool hand to each point [m]
    spacing_m: float = float("nan")  # tie mode: distance between neighbouring points [m]


def run_episode(env: SkillEnv, policy: Policy, height: float, seed: int,
                options: dict | None = None) -> EpisodeResult:
    """Roll out ``policy`` from the default start (no RSI) at ``height`` (``options``: more reset options, e.g.
    a tie-mode episode's ``ties``, ``spacing`` and ``cycle_s``)."""
    obs, _ = env.reset(seed=seed, options={"height": height, "rsi": False, **(options or {})})
    done = False
    completion = float("nan")
    min_dist = float("inf")
    steps = 0
    info: dict = {}
    data, dt = env.data, env.cfg.control_dt
    tie_dist: list[float] = []
    torque_sq, torque_n = 0.0, 0
    joints = [data.qpos[7:].copy()]
    jerk_sq, jerk_n = 0.0, 0
    assert env.reference is not None
    stand_z = 0.95 * float(env.reference.qpos[0, 2])  # the reference's standing root height, 5 % slack
    root = env.data.xpos[env.idx.root_body]
    lower, rise = float("nan"), float("nan")
    root_z = [float(root[2])]
    tool_min: list[float] = []  # tie mode: closest approach per tie point so far
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs[None])[0])
        steps += 1
        # One-point areas run on the reference clock; tie mode holds that clock, so it counts elapsed time.
        now = info["elapsed"] if "elapsed" in info else info["t"] - env.t_start
        min_dist = min(min_dist, info["hand_dist"])
        if "tool_dist" in info:
            k = info["ties_done"] - int(info["tie_finished"])  # the point this step worked on
            if k < info["ties"]:
                tool_min.extend([float("inf")] * (k + 1 - len(tool_min)))
                tool_min[k] = min(tool_min[k], info["tool_dist"])
        if 0.0 < info["progress"] < 1.0:
            tie_dist.append(info["hand_dist"])
        if np.isnan(lower) and info["in_area"]:
            lower = now
        if np.isnan(completion) and info["progress"] >= 1.0:
            completion = now
        elif not np.isnan(completion) and np.isnan(rise) and float(root[2]) >= stand_z:
            rise = now - completion
        done = term or trunc
        root_z.append(float(root[2]))
        if not np.all(np.isfinite(data.qpos)):  # an unstable step: no effort or jerk from its numbers
            continue
        force = data.actuator_force
        torque_sq += float(force @ force)
        torque_n += force.shape[0]
        joints.append(data.qpos[7:].copy())
        if len(joints) >= 4:
            q0, q1, q2, q3 = joints[-4:]
            j = (q3 - 3.0 * q2 + 3.0 * q1 - q0) / dt**3
            jerk_sq += float(j @ j)
            jerk_n += j.shape[0]
            del joints[0]
    ties: dict = {}
    if "tool_dist" in info:
        done_at = info.get("tie_done_at", [])
        tie_s = tuple(float(b - a) for a, b in zip(done_at, done_at[1:], strict=False))
        cycle = float(env.area.work_s)
        ties = {"ties": int(info["ties"]), "ties_done": int(info["ties_done"]), "tie_s": tie_s,
                "reach_s": tuple(x - cycle for x in tie_s), "tool_min_dist_m": tuple(tool_min),
                "spacing_m": _spacing(env)}
    phases = {} if info["fallen"] or not np.all(np.isfinite(root_z)) else bend_phases(np.asarray(root_z))
    nan = float("nan")
    lower_posture = (phases["lower"][1] - phases["lower"][0]) * dt if phases else nan
    rise_posture = (phases["rise"][1] - phases["rise"][0]) * dt if phases else nan
    return EpisodeResult(height, seed, bool(info.get("is_success", False)), bool(info["fallen"]),
                         bool(info["progress"] >= 1.0), completion, min_dist, steps,
                         float(np.median(tie_dist)) if tie_dist else float("nan"),
                         float(np.sqrt(torque_sq / torque_n)) if torque_n else float("nan"),
                         float(np.sqrt(jerk_sq / jerk_n)) if jerk_n else float("nan"), lower, rise,
                         lower_posture_s=lower_posture, rise_posture_s=rise_posture, **ties)


def _spacing(env: SkillEnv) -> float:
    """Distance between the first two tie points of the episode (NaN with one point) [m]."""
    pts = env.ties.points if env.ties is not None else np.zeros((1, 3))
    return float(np.linalg.norm(pts[1] - pts[0])) if len(pts) > 1 else float("nan")


def zero_policy(obs: np.ndarray) -> np.ndarray:
    """The kinematic reference alone (residual 0): the no-learning baseline in residual mode."""
    return np.zeros((obs.shape[0], 28), dtype=np.float32)


def evaluate(env: SkillEnv, policy: Policy, heights: Sequence[float], episodes: int, seed: int = 10_000,
             progress: Callable[[int], None] | None = None) -> list[EpisodeResult]:
    """``episodes`` episodes per height with seeds ``seed + i`` (the same episodes for every method)."""
    out = []
    for h in heights:
        for i in range(episodes):
            out.append(run_episode(env, policy, float(h), seed + i))
            if progress is not None:
                progress(1)
    return out


def reference_completion_s(env: SkillEnv, height: float) -> float:
    """Completion time of the demonstration (kinematic reference) at ``height`` from the episode start:
    tie start + work_s − start time."""
    env.reset(seed=0, options={"height": height, "rsi": False})
    assert env.reference is not None
    return env.reference.tie_interval[0] + env.cfg.work_s - env.t_start


def summarise(results: Sequence[EpisodeResult], env: SkillEnv, decimals: int = 2) -> dict[str, dict[str, float | None]]:
    """Per-height success rate, median completion time, demo completion time, median min hand distance
    (keyed by the height with ``decimals`` decimals)."""
    by_h: dict[str, dict[str, float | None]] = {}
    for h in sorted({r.height for r in results}):
        rs = [r for r in results if r.height == h]
        times = [r.completion_s for r in rs if r.finished]
        by_h[f"{h:.{decimals}f}"] = {
            "success_rate": float(np.mean([r.success for r in rs])),
            "fall_rate": float(np.mean([r.fell for r in rs])),
            "median_duration_s": float(np.median(times)) if times else None,
            "demo_duration_s": reference_completion_s(env, h),
            "min_hand_dist_m": float(np.median([r.min_hand_dist_m for r in rs])),
            "tie_hand_dist_m": _nanmedian([r.tie_hand_dist_m for r in rs]),
            "effort_nm": _nanmedian([r.effort_nm for r in rs]),
            "jerk": _nanmedian([r.jerk for r in rs]),
            "lower_s": _nanmedian([r.lower_s for r in rs]),
            "rise_s": _nanmedian([r.rise_s for r in rs]),
            "lower_posture_s": _nanmedian([r.lower_posture_s for r in rs]),
            "rise_posture_s": _nanmedian([r.rise_posture_s for r in rs]),
            "episodes": len(rs),
        }
        if any(r.ties for r in rs):  # tie mode: the tie points
            n_ties = sum(r.ties for r in rs)
            reached = [d for r in rs for d in r.tool_min_dist_m]
            by_h[f"{h:.{decimals}f}"].update({
                "ties": n_ties,
                "ties_done_rate": sum(r.ties_done for r in rs) / n_ties,
                "tool_within_3cm_rate": float(np.mean([d <= 0.03 for d in reached] + [False] * (n_ties - len(reached)))),
                "median_tie_s": _nanmedian([x for r in rs for x in r.tie_s]),
                "median_reach_s": _nanmedian([x for r in rs for x in r.reach_s]),
                "median_tool_min_dist_m": _nanmedian(reached),
            })
    return by_h


def _nanmedian(values: Sequence[float]) -> float | None:
    """Median of the finite values; None if there are none (JSON has no NaN)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else None


def compare_methods(results: dict[str, Sequence[EpisodeResult]]) -> list[dict[str, float | str]]:
    """Pairwise two-sided Mann-Whitney U tests on completion time and on min hand distance."""
    names = list(results)
    rows: list[dict[str, float | str]] = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            for metric in ("completion_s", "min_hand_dist_m"):
                xa = np.array([getattr(r, metric) for r in results[a]], dtype=float)
                xb = np.array([getattr(r, metric) for r in results[b]], dtype=float)
                # Unfinished episodes count as the longest possible time (rank-based test).
                cap = np.nanmax(np.concatenate([xa, xb, [0.0]])) + 1.0
                xa, xb = np.nan_to_num(xa, nan=cap), np.nan_to_num(xb, nan=cap)
                if np.all(xa == xa[0]) and np.all(xb == xa[0]):
                    u, p = float(len(xa) * len(xb) / 2), 1.0
                else:
                    res = mannwhitneyu(xa, xb, alternative="two-sided")
                    u, p = float(res.statistic), float(res.pvalue)
                rows.append({"a": a, "b": b, "metric": metric, "U": u, "p": p,
                             "median_a": float(np.median(xa)), "median_b": float(np.median(xb))})
    return rows
