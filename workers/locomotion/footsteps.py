"""Footsteps along a path: turn in place toward it, walk it turning at most a little per step, stop at its end.

A whole course planned at once: this module gives the footsteps, :func:`workers.locomotion.planned.plan_steps`
the ZMP / COM / sole trajectories and :func:`workers.locomotion.planned.plan_targets` the PD targets. Played
open loop with zero residual from standing on 40 evaluation courses it stands a median 7.3 s, against 1.5 s
for the single planned cycle blended in by the reference speed (``benchmarks/walk_reference_open_loop.py``).
The trained walk uses the step-at-a-time version of the same plans (:mod:`workers.locomotion.stepping`), which
corrects each step from the body's pose; this one is the open-loop comparison in that benchmark.

Per step (0.5 s, alternating feet, the right foot first) a walking frame with centre ``c`` and heading ψ
moves: the heading toward the path point ``lookahead_m`` past ``c``'s projection is compared with ψ; above
``turn_in_place_rad`` the step turns in place (length 0, at most ``turn_place_rad``), else it turns at most
``turn_walk_rad`` and advances at most ``step_m`` (ramping up by half a step per step from a stop, and down
to the distance left). The swing foot lands ``half_width_m`` beside ``c`` at the new heading. Near the
goal a last step brings the feet side by side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workers.errors import ConfigError
from workers.locomotion.course import wrap_angle
from workers.locomotion.path_track import cumulative, point_at, project

Step = tuple[int, np.ndarray, np.ndarray, float, float]  # (swing side, from, to, heading from, heading to)


@dataclass(frozen=True)
class FootstepConfig:
    """How footsteps follow a path."""

    step_m: float = 0.3  # longest step [m]
    turn_walk_rad: float = 0.2  # largest heading change of a walking step [rad]
    turn_place_rad: float = 0.3  # largest heading change of a step in place [rad]
    turn_in_place_rad: float = 0.6  # heading error above which a step turns in place [rad]
    half_width_m: float = 0.09  # each foot's distance from the walking frame's centre line [m]
    lookahead_m: float = 0.45  # the heading aims at the path point this far past the centre's projection [m]
    goal_tol_m: float = 0.05  # the centre within this of the goal ends the walk [m]
    max_steps: int = 400  # a path needing more steps is refused [1]

    def __post_init__(self) -> None:
        if not 0.0 < self.step_m <= 0.8:
            raise ConfigError(f"footsteps: step_m must be in (0, 0.8] m, got {self.step_m}")
        if not (0.0 < self.turn_walk_rad <= 0.8 and 0.0 < self.turn_place_rad <= 0.8):
            raise ConfigError("footsteps: turn_walk_rad and turn_place_rad must be in (0, 0.8] rad")



def _normal(yaw: float) -> np.ndarray:
    return np.array([-math.sin(yaw), math.cos(yaw)])


def start_feet(xy: np.ndarray, yaw: float, cfg: FootstepConfig) -> dict[int, np.ndarray]:
    """Standing feet (0 left, 1 right) of a body at ``xy`` facing ``yaw``."""
    c = np.asarray(xy, dtype=np.float64)
    return {0: c + cfg.half_width_m * _normal(yaw), 1: c - cfg.half_width_m * _normal(yaw)}


def plan_footsteps(points: np.ndarray, start_yaw: float, cfg: FootstepConfig | None = None) -> list[Step]:
    """Footsteps of a body standing at ``points[0]`` facing ``start_yaw`` that follows the polyline
    ``points`` (K + 1, 2) to its end (see the module docstring)."""
    cfg = cfg or FootstepConfig()
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        pts = np.vstack([pts, pts])
    s_vertex = cumulative(pts)
    length = float(s_vertex[-1])
    goal = pts[-1]
    c, yaw = pts[0].copy(), float(start_yaw)
    feet = start_feet(c, yaw, cfg)
    feet_yaw = {0: yaw, 1: yaw}
    seq: list[Step] = []
    side, s, last_len = 1, 0.0, 0.0
    while True:
        if len(seq) >= cfg.max_steps:
            raise ConfigError(f"footsteps: the path ({length:.1f} m) needs more than {cfg.max_steps} steps")
        s = max(s, project(pts, s_vertex, c, s, 2.0 * cfg.step_m + cfg.lookahead_m).s)
        to_goal = float(np.hypot(*(goal - c)))
        if to_goal <= cfg.goal_tol_m or (s >= length - 1e-6 and to_goal < 0.5 * cfg.step_m):
            break
        aim = point_at(pts, s_vertex, min(s + cfg.lookahead_m, length)) if to_goal > cfg.lookahead_m else goal
        err = wrap_angle(math.atan2(aim[1] - c[1], aim[0] - c[0]) - yaw)
        if abs(err) > cfg.turn_in_place_rad:
            d_yaw, step = float(np.clip(err, -cfg.turn_place_rad, cfg.turn_place_rad)), 0.0
        else:
            d_yaw = float(np.clip(err, -cfg.turn_walk_rad, cfg.turn_walk_rad))
            step = min(cfg.step_m, last_len + 0.5 * cfg.step_m, to_goal)
        mid = yaw + 0.5 * d_yaw
        c = c + step * np.array([math.cos(mid), math.sin(mid)])
        yaw += d_yaw
        to = c + (1.0 if side == 0 else -1.0) * cfg.half_width_m * _normal(yaw)
        seq.append((side, feet[side].copy(), to, feet_yaw[side], yaw))
        feet[side], feet_yaw[side] = to, yaw
        side, last_len = 1 - side, step
    # Feet side by side: the trailing foot steps beside the leading one.
    to = c + (1.0 if side == 0 else -1.0) * cfg.half_width_m * _normal(yaw)
    if float(np.hypot(*(to - feet[side]))) > 0.02 or abs(wrap_angle(yaw - feet_yaw[side])) > 0.02:
        seq.append((side, feet[side].copy(), to, feet_yaw[side], yaw))
    return seq
