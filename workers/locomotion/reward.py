"""Task reward of the walking skill: follow the path at the reference speed, face along it, stay on it,
stand still at the goal. Each term is weighted here (times ω^T); the imitation part ω^I·R^I is added by
the GAIL reward wrapper under ``imitation``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class WalkRewardConfig:
    """Weights and kernel widths of the task reward."""

    w_task: float = 0.75  # ω^T; the imitation weight is 1 - w_task
    w_velocity: float = 0.45  # share of the task reward for the planar velocity toward the carrot point
    w_heading: float = 0.2  # share for facing along the path
    w_lateral: float = 0.2  # share for staying on the polyline
    w_goal: float = 0.15  # share for standing still within goal_m of the goal
    w_upright: float = 0.0  # share for an upright pelvis (balance shaping)
    upright_sigma: float = 0.3  # pelvis tilt at which the upright kernel is e^-1 [rad]
    velocity_sigma: float = 0.35  # velocity error at which the velocity kernel is e^-1 [m/s]
    heading_sigma: float = 0.6  # heading error at which the heading kernel is e^-1 [rad]
    lateral_sigma: float = 0.2  # lateral deviation at which the lateral kernel is e^-1 [m]
    goal_m: float = 0.3  # radius around the goal counted as reached [m]
    still_sigma: float = 0.3  # speed at which the goal kernel is e^-1 [m/s]
    w_pose: float = 0.0  # share for tracking the reference joints (DeepMimic's pose term, dense guidance)
    pose_sigma: float = 0.25  # RMS joint error at which the pose kernel is e^-1 [rad]
    # "sum": the terms add (a body standing still on the path keeps heading, lateral, upright and pose:
    # ~2/3 of the walking reward, and session 9's run learned to stand, models/walk/NOTES.md run 3);
    # "gated": heading, lateral, upright and pose are scaled by the velocity kernel, so they pay only
    # while the body moves as commanded (standing mid-path earns ~5 % of walking); "gated_turn": as "gated", and
    # moving as commanded also means turning at the reference's yaw rate: the velocity term and the gate are
    # both multiplied by the turn kernel. Run 6 with "gated" and a planned turn in place learned to march in place
    # without turning: its velocity target was 0 there, so standing earned ~0.6 per step for the whole episode.
    composition: Literal["sum", "gated", "gated_turn"] = "sum"
    # The speed of the velocity target: "reference", the reference gait's speed (slowed while the body faces
    # away from the path, so a policy that keeps facing away keeps its target at 0.3 × speed: run 4 learned
    # exactly that, models/walk/NOTES.md); "path", the speed the path asks (corners and the goal only).
    speed_target: Literal["reference", "path"] = "reference"
    # Share for turning at the reference's yaw rate (the planned steps' turn per step time; gated like heading):
    # a turn in place has no velocity to reward, and the heading kernel is ~0 beyond 90° of error.
    w_turn: float = 0.0
    turn_sigma: float = 0.5  # yaw-rate error at which the turn kernel is e^-1 [rad/s] (rates averaged over a step)
    # gated_turn: the share of the gate kept when the body does not turn at all, (floor + (1 - floor) · k_turn):
    # a floor of 0 pays nothing once a planned turn starts, so surviving it earned nothing (run 7's first
    # 1.6 M samples: episodes stayed at 1.6 s, the end of the planned start).
    turn_floor: float = 0.0

    @property
    def w_imitation(self) -> float:
        return 1.0 - self.w_task


def walk_reward_terms(v_err: float, heading_err: float, lateral: float, goal_dist: float, speed: float,
                      tilt: float, cfg: WalkRewardConfig, pose_rms: float = 0.0,
                      yaw_rate_err: float = 0.0) -> dict[str, float]:
    """Weighted task terms (sum = the env's reward before imitation).

    ``v_err``: |planar root velocity − desired velocity| [m/s]; ``heading_err`` [rad]; ``lateral``:
    distance from the path [m]; ``goal_dist``: planar distance to the goal [m]; ``speed``: planar root
    speed [m/s]; ``tilt``: angle of the pelvis z axis from vertical [rad]; ``pose_rms``: RMS difference of
    the joints from the kinematic reference [rad] (the ``pose`` term appears only when ``w_pose`` > 0);
    ``yaw_rate_err``: body yaw rate − the reference's [rad/s] (the ``turn`` term, only when ``w_turn`` > 0).
    """
    w = cfg.w_task
    at_goal = goal_dist < cfg.goal_m
    k_v = math.exp(-((v_err / cfg.velocity_sigma) ** 2))
    if cfg.composition == "gated_turn":
        k_v *= cfg.turn_floor + (1.0 - cfg.turn_floor) * math.exp(-((yaw_rate_err / cfg.turn_sigma) ** 2))
    g = w * (k_v if cfg.composition in ("gated", "gated_turn") else 1.0)
    out = {
        "velocity": w * cfg.w_velocity * k_v,
        "heading": g * cfg.w_heading * math.exp(-((heading_err / cfg.heading_sigma) ** 2)),
        "lateral": g * cfg.w_lateral * math.exp(-((lateral / cfg.lateral_sigma) ** 2)),
        "goal": w * cfg.w_goal * (math.exp(-((speed / cfg.still_sigma) ** 2)) if at_goal else 0.0),
        "upright": g * cfg.w_upright * math.exp(-((tilt / cfg.upright_sigma) ** 2)),
    }
    if cfg.w_pose > 0.0:
        out["pose"] = g * cfg.w_pose * math.exp(-((pose_rms / cfg.pose_sigma) ** 2))
    if cfg.w_turn > 0.0:
        out["turn"] = g * cfg.w_turn * math.exp(-((yaw_rate_err / cfg.turn_sigma) ** 2))
    return out
