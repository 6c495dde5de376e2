"""The walking command and the phase-driven kinematic reference it drives (the executor's side of the skill).

Each control step a :class:`CommandState` (per walker: path position, reference speed, gait phase) is
advanced from the body's root pose; it yields

- the command features the policy sees (``COMMAND_DIM``): the next two path waypoints in the body's
  heading frame (x forward, y left) [m], a flag that the next waypoint is the goal, the reference speed
  [m/s] and the gait phase (sin, cos);
- the kinematic reference joints (the procedural gait at that phase, its amplitude scaled by the
  reference speed; standing when the reference speed is zero), on which residual actions are added.

The reference speed follows the path: it ramps up from standing, slows for corners (more for sharper
turns) and while the body faces away from the path, and comes to zero at the goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workers.errors import ConfigError
from workers.locomotion import stepping
from workers.locomotion.cycle import GaitCycle
from workers.locomotion.path_track import cumulative, next_waypoints, point_at, project
from workers.locomotion.stepping import StepFamily, StepperConfig, StepperState

try:  # the gait moves from workers/locomotion/gait.py to workers/locomotion/gait.py (issue #13)
    from workers.locomotion.gait import GaitConfig, gait_joints
except ImportError:  # pragma: no cover - before the move
    from workers.locomotion.gait import GaitConfig, gait_joints  # type: ignore[no-redef]

COMMAND_DIM = 8
#: Slices into the command features.
COMMAND_SLICES = {"waypoint_1": slice(0, 2), "waypoint_2": slice(2, 4), "last": slice(4, 5),
                  "speed": slice(5, 6), "phase": slice(6, 8)}


@dataclass(frozen=True)
class CommandConfig:
    """The command generator and the reference gait."""

    speed_mps: float = 1.3  # nominal walking speed [m/s]
    accel_mps2: float = 1.2  # reference speed ramp-up [m/s²]
    decel_mps2: float = 0.8  # braking assumed for corners and the goal [m/s²]
    stop_m: float = 0.1  # remaining path length at which the reference speed is zero [m]
    corner_min_frac: float = 0.4  # reference speed at a 180° corner, as a fraction of speed_mps
    facing_min_frac: float = 0.3  # reference speed floor while facing away from the path (fraction)
    stride_m: float = 1.3  # gait cycle length at the nominal speed [m]
    lookahead_m: float = 0.6  # carrot point this far ahead of the projection [m]
    window_m: float = 1.5  # forward search window of the path projection [m]
    max_waypoint_m: float = 5.0  # waypoint vectors longer than this are scaled down to it [m]
    # "procedural" gait, "mocap_cycle" (fitted to the clips), "planned_cycle" or "planned_family" (planned steps
    # chosen one at a time from the body's pose: workers.locomotion.stepping)
    reference: str = "procedural"
    planned_step_m: float = 0.3  # planned_cycle: step length of the planned walk [m] (workers.locomotion.planned)
    planned_step_s: float = 0.5  # planned_cycle: duration of one step [s]
    planned_pelvis_z: float = 0.90  # planned_cycle: pelvis height [m]
    gait: GaitConfig = GaitConfig()  # the procedural gait (hip, knee, arm amplitudes)
    stepper: StepperConfig = StepperConfig()  # planned_family: how the next step is chosen


@dataclass
class CommandState:
    """Per-walker state of the command generator (mutable; one per worker)."""

    points: np.ndarray  # (K + 1, 2) path vertices, start first [m]
    s_vertex: np.ndarray  # (K + 1,) arc length at each vertex [m]
    s: float = 0.0  # path projection [m]
    lateral: float = 0.0  # distance from the path [m]
    v_ref: float = 0.0  # reference speed [m/s]
    phase: float = 0.0  # gait phase [rad]
    v_path: float = 0.0  # the speed the path asks, ramped like v_ref but not slowed for facing away [m/s]
    stepper: StepperState | None = None  # planned_family: the step chooser's state (made on first use)

    @staticmethod
    def start(points: np.ndarray) -> CommandState:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(pts) == 1:
            pts = np.vstack([pts, pts])
        return CommandState(pts, cumulative(pts))

    @property
    def length(self) -> float:
        return float(self.s_vertex[-1])

    @property
    def goal(self) -> np.ndarray:
        return self.points[-1]


def heading_of(quat: np.ndarray) -> float:
    """Yaw of a (w, x, y, z) quaternion's x axis projected on the ground [rad]."""
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def path_heading(st: CommandState, s: float, ahead: float = 0.3) -> float:
    """Direction of the path around arc length ``s`` [rad]."""
    a = point_at(st.points, st.s_vertex, s - 0.05)
    b = point_at(st.points, st.s_vertex, s + ahead)
    if float(np.hypot(*(b - a))) < 1e-6:
        d = st.points[-1] - st.points[-2]
        return math.atan2(d[1], d[0])
    return math.atan2(b[1] - a[1], b[0] - a[0])


def target_speed(st: CommandState, yaw: float, cfg: CommandConfig, facing: bool = True) -> float:
    """Reference speed the path asks for at the current projection [m/s] (before the ramp limit); with
    ``facing`` it is also slowed while the body faces away from the path (the reference gait's speed)."""
    v = cfg.speed_mps
    remaining = st.length - st.s
    v = min(v, math.sqrt(2.0 * cfg.decel_mps2 * max(remaining - cfg.stop_m, 0.0)))
    i, _ = next_waypoints(st.s_vertex, st.s)
    if i < len(st.points) - 1:  # an interior corner ahead
        d_in = st.points[i] - st.points[i - 1]
        d_out = st.points[i + 1] - st.points[i]
        turn = abs(_wrap(math.atan2(d_out[1], d_out[0]) - math.atan2(d_in[1], d_in[0])))
        v_c = cfg.speed_mps * (1.0 - (1.0 - cfg.corner_min_frac) * turn / math.pi)
        d_c = float(st.s_vertex[i]) - st.s
        v = min(v, math.sqrt(v_c * v_c + 2.0 * cfg.decel_mps2 * max(d_c, 0.0)))
    if facing:
        err = _wrap(path_heading(st, st.s) - yaw)
        v = min(v, cfg.speed_mps * max(cfg.facing_min_frac, math.cos(err)))
    return max(v, 0.0) if remaining > cfg.stop_m else 0.0


def _stepper(st: CommandState) -> StepperState:
    if st.stepper is None:
        st.stepper = StepperState()
    return st.stepper


def _ramp(v: float, target: float, dt: float, cfg: CommandConfig) -> float:
    """``v`` moved toward ``target`` within the ramp limits (up ``accel_mps2``, down 2 × ``decel_mps2``), ≥ 0."""
    return max(v + min(max(target - v, -2.0 * cfg.decel_mps2 * dt), cfg.accel_mps2 * dt), 0.0)


def advance(st: CommandState, xy: np.ndarray, yaw: float, dt: float, cfg: CommandConfig,
            family: StepFamily | None = None) -> None:
    """Update ``st`` for a body at ``xy`` [m] facing ``yaw`` [rad] after a control step of ``dt`` [s]
    (``family``: the planned steps of reference ``planned_family``)."""
    p = project(st.points, st.s_vertex, np.asarray(xy, dtype=np.float64), st.s, cfg.window_m)
    st.s, st.lateral = max(st.s, p.s), p.lateral
    if cfg.reference == "planned_family":
        if family is None:
            raise ConfigError("command.reference is 'planned_family' but no step family was given; build one with "
                              "workers.locomotion.stepping.build_family()")
        stp = _stepper(st)
        stepping.advance(stp, family, cfg.stepper, st.points, st.s_vertex, st.s, np.asarray(xy, np.float64), yaw)
        st.v_ref = stepping.speed(stp, family)
        st.phase = family.phase_at(stp.k)
        st.v_path = _ramp(st.v_path, target_speed(st, yaw, cfg, facing=False), dt, cfg)
        return
    st.v_ref = _ramp(st.v_ref, target_speed(st, yaw, cfg), dt, cfg)
    st.v_path = _ramp(st.v_path, target_speed(st, yaw, cfg, facing=False), dt, cfg)
    alpha = min(1.0, st.v_ref / cfg.speed_mps)
    if alpha > 0.02:
        st.phase = (st.phase + 2.0 * math.pi * dt * (cfg.speed_mps / cfg.stride_m) * (0.5 + 0.5 * alpha)) % (2 * math.pi)


def features(st: CommandState, xy: np.ndarray, yaw: float, cfg: CommandConfig) -> np.ndarray:
    """Command features (COMMAND_DIM,) float64 for a body at ``xy`` facing ``yaw`` (see module docstring)."""
    i, j = next_waypoints(st.s_vertex, st.s)
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.empty(COMMAND_DIM)
    for k, w in ((0, st.points[i]), (2, st.points[j])):
        dx, dy = float(w[0] - xy[0]), float(w[1] - xy[1])
        fx, fy = c * dx + s * dy, -s * dx + c * dy
        n = math.hypot(fx, fy)
        if n > cfg.max_waypoint_m:
            fx, fy = fx * cfg.max_waypoint_m / n, fy * cfg.max_waypoint_m / n
        out[k], out[k + 1] = fx, fy
    out[4] = 1.0 if i == len(st.points) - 1 else 0.0
    out[5] = st.v_ref
    out[6], out[7] = math.sin(st.phase), math.cos(st.phase)
    return out


def reference_joints(st: CommandState, cfg: CommandConfig, cycle: GaitCycle | StepFamily | None = None) -> np.ndarray:
    """Kinematic reference joints (NUM_JOINTS,) [rad]: the gait at ``st.phase`` (the procedural gait, or
    ``cycle`` when ``cfg.reference`` is "mocap_cycle" or "planned_cycle"), blended toward standing (zeros,
    or the cycle's ``stand`` targets) by the reference speed; for "planned_family" the planned step of the
    step chooser (``cycle`` is then the :class:`~workers.locomotion.stepping.StepFamily`)."""
    if cfg.reference == "planned_family":
        if not isinstance(cycle, StepFamily):
            raise ConfigError("command.reference is 'planned_family' but no step family was given; build one with "
                              "workers.locomotion.stepping.build_family()")
        return stepping.targets(_stepper(st), cycle, cfg.stepper)
    alpha = min(1.0, st.v_ref / cfg.speed_mps)
    if cfg.reference in ("mocap_cycle", "planned_cycle"):
        if not isinstance(cycle, GaitCycle):
            raise ConfigError(f"command.reference is {cfg.reference!r} but no gait cycle was given; fit one with "
                              "workers.locomotion.cycle.fit_cycle(clips) or workers.locomotion.planned.planned_cycle(), "
                              "or use reference 'procedural'")
        if cycle.stand is not None:
            return cycle.stand + alpha * (cycle.joints(st.phase) - cycle.stand)
        return alpha * cycle.joints(st.phase)
    q, _ = gait_joints(st.phase / (2.0 * math.pi) * cfg.gait.stride_m, cfg.gait)
    return alpha * q


def carrot(st: CommandState, cfg: CommandConfig) -> np.ndarray:
    """Point ``lookahead_m`` ahead of the projection along the path [m] (the goal at the end)."""
    return point_at(st.points, st.s_vertex, st.s + cfg.lookahead_m)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
