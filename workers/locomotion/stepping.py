"""The walk's reference as planned steps chosen one at a time (``command.reference: planned_family``).

Why (measured open loop, zero residual, on the first 12 evaluation courses; ``models/walk/NOTES.md``):
the single planned cycle blended in from standing by the reference speed falls after 1.1 s on a straight
line and cannot turn (turning was left to the policy: 124 of 200 evaluation courses of run 5 fell within 3 s
of a standing start turned away from the path). The planned plan's own start from standing, a turn in place of
0.3 rad per step (upright for all 10.3 s, 255° of 258° turned) and its stop are dynamically consistent. So:

- a **family** of steady-state planned cycles (:func:`workers.locomotion.planned.planned_cycle`) over a grid
  of step lengths (0 = in place) and heading changes per step, all sharing one footstep timing and phase;
- the **start**: the planned in-place march's own first ``start_steps`` steps from standing (its COM shift
  before the first lift), then the family;
- per step, at each step boundary, the next step's length and turn are **chosen from the body's pose** and the
  path (turn in place when facing away, else walk turning a little, ramp the step up from a stop and down
  before the goal): the reference follows the path closed loop;
- the **stop**: once the steps are back to zero in place near the goal, the in-place march plan's last two
  steps to standing.

Between boundaries the step parameters move from the last step's to the new one's with a smoothstep, and
the joints are the bilinear blend of the four neighbouring cycles' Fourier coefficients.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workers.errors import ConfigError
from workers.locomotion.course import wrap_angle
from workers.locomotion.cycle import basis
from workers.locomotion.path_track import point_at, project


@dataclass(frozen=True)
class StepperConfig:
    """How the next step is chosen."""

    turn_walk_rad: float = 0.15  # largest heading change of a walking step [rad]
    turn_place_rad: float = 0.3  # largest heading change of a step in place [rad]
    turn_in_place_rad: float = 0.6  # heading error above which the step turns in place [rad]
    lookahead_m: float = 0.45  # the heading aims at the path point this far past the body's projection [m]
    stop_m: float = 0.2  # within this of the goal the steps go back to in place, then stop [m]
    start_steps: int = 2  # steps of the planned in-place start before the family takes over [1]

    def __post_init__(self) -> None:
        if not (0.0 < self.turn_walk_rad <= 0.8 and 0.0 < self.turn_place_rad <= 0.8):
            raise ConfigError("stepper: turn_walk_rad and turn_place_rad must be in (0, 0.8] rad")
        if not 1 <= self.start_steps <= 8:
            raise ConfigError(f"stepper: start_steps must be in 1..8, got {self.start_steps}")


@dataclass(frozen=True)
class StepFamily:
    """Planned cycles over (step length, turn per step), the planned start and stop, and their timing."""

    steps_m: np.ndarray  # (nL,) step lengths of the grid, increasing, first 0 [m]
    turns_rad: np.ndarray  # (nT,) heading changes per step, increasing [rad]
    coeffs: np.ndarray  # (nL, nT, 1 + 2H, 28) Fourier coefficients of the PD targets
    start: np.ndarray  # (k_start, 28) the in-place plan's PD targets from standing, one per control frame
    stop: np.ndarray  # (k_stop, 28) its last two steps to standing
    stand: np.ndarray  # (28,) standing PD targets (with the static feed-forward)
    stand_qpos: np.ndarray  # (nq,) the planned standing pose the walk starts from (root at the origin, facing +x)
    per_step: int  # control frames per step
    k_init: int  # frames of standing before the first step
    phase0: float  # frame (from the start) at which the gait phase is 0 (left hip passing the right)
    step_s: float  # duration of one step [s]
    # Mid-walk start states (reference-state initialisation) from every cycle's steady state, every 4th frame:
    rsi_qpos: np.ndarray  # (M, nq) poses (root at the plan's position)
    rsi_qvel: np.ndarray  # (M, nv) velocities (free-joint linear part in world axes)
    rsi_phase: np.ndarray  # (M,) gait phase of each state [rad]
    rsi_step: np.ndarray  # (M, 2) the (step length [m], turn [rad]) of the cycle each state walks

    @property
    def harmonics(self) -> int:
        return (self.coeffs.shape[2] - 1) // 2

    @property
    def max_step_m(self) -> float:
        return float(self.steps_m[-1])

    def phase_at(self, k: float) -> float:
        """Gait phase of control frame ``k`` [rad, wrapped]."""
        return (2.0 * math.pi * (k - self.phase0) / (2 * self.per_step)) % (2.0 * math.pi)

    def joints(self, phase: float, step_m: float, turn_rad: float) -> np.ndarray:
        """PD targets (28,) of the blended cycle at ``phase``."""
        li = _grid_pos(self.steps_m, step_m)
        ti = _grid_pos(self.turns_rad, turn_rad)
        l0, t0 = min(int(li), len(self.steps_m) - 2), min(int(ti), len(self.turns_rad) - 2)
        a, b = li - l0, ti - t0
        c = ((1 - a) * (1 - b) * self.coeffs[l0, t0] + a * (1 - b) * self.coeffs[l0 + 1, t0]
             + (1 - a) * b * self.coeffs[l0, t0 + 1] + a * b * self.coeffs[l0 + 1, t0 + 1])
        return basis(np.array([phase]), self.harmonics)[0] @ c

    def save(self, path: Path) -> None:
        from workers.atomic import save_npz

        save_npz(path, **{f.name: np.asarray(getattr(self, f.name)) for f in dataclasses.fields(self)})

    @staticmethod
    def load(path: Path) -> StepFamily:
        with np.load(path, allow_pickle=False) as z:
            kw = {f.name: z[f.name] for f in dataclasses.fields(StepFamily)}
        for name in ("per_step", "k_init"):
            kw[name] = int(kw[name])
        for name in ("phase0", "step_s"):
            kw[name] = float(kw[name])
        return StepFamily(**kw)


def _grid_pos(grid: np.ndarray, x: float) -> float:
    """Fractional index of ``x`` in the increasing ``grid`` (clamped to its ends)."""
    return float(np.interp(x, grid, np.arange(len(grid), dtype=np.float64)))


def build_family(step_m: float = 0.3, step_s: float = 0.5, pelvis_z: float = 0.90,
                 steps_m: tuple[float, ...] = (0.0, 0.15, 0.3), turns_rad: tuple[float, ...] = (-0.3, -0.15, 0.0, 0.15, 0.3),
                 start_steps: int = 2) -> StepFamily:
    """Plan the family (about 10 s of planning on one core for the default 15 cycles)."""
    from workers.locomotion.planned import PlannedGaitConfig, phase_offset, planned_cycle, planned_frames

    base = PlannedGaitConfig(step_m=step_m, step_s=step_s, pelvis_z=pelvis_z)
    if steps_m[0] != 0.0 or list(steps_m) != sorted(steps_m) or list(turns_rad) != sorted(turns_rad):
        raise ConfigError("step family: steps_m must start at 0 and both grids must increase")
    offset = phase_offset(base)  # one straight plan fixes the phase of every cycle of this timing
    coeffs_l, rq, rv, rp, rs = [], [], [], [], []
    for L in steps_m:
        row = []
        for t in turns_rad:
            cycle, starts = planned_cycle(dataclasses.replace(base, step_m=L, turn_rad=t), by_timing=True, offset=offset)
            row.append(cycle.coeffs)
            sl = slice(None, None, 4)
            rq.append(starts.qpos[sl])
            rv.append(starts.qvel[sl])
            rp.append(starts.phase[sl])
            rs.append(np.tile([L, t], (len(starts.phase[sl]), 1)))
        coeffs_l.append(row)
    coeffs = np.array(coeffs_l)
    march = dataclasses.replace(base, step_m=0.0)
    plan, q, _, targets = planned_frames(march)
    per_step = int(round(step_s * 30))
    k_init = int(round(plan.t_init * 30))
    k0 = int(round((plan.t_init + base.first_cycle_step * step_s) * 30))
    lead = base.lead_frames
    k_start = k_init + start_steps * per_step
    tail = int(round((plan.t_init + (base.steps - 2) * step_s) * 30))  # an even step: the right foot swings
    stop = targets[tail + lead:]
    return StepFamily(np.asarray(steps_m, float), np.asarray(turns_rad, float), coeffs,
                      targets[lead:k_start + lead].copy(), stop.copy(), targets[lead].copy(), q[0].copy(), per_step,
                      k_init, float(k0 + offset), step_s, np.concatenate(rq), np.concatenate(rv), np.concatenate(rp),
                      np.concatenate(rs))


@dataclass
class StepperState:
    """Per-walker state of the step chooser (mutable)."""

    k: int = 0  # control frames since the walk began
    prev: tuple[float, float] = (0.0, 0.0)  # (step length [m], turn [rad]) of the last step
    new: tuple[float, float] = (0.0, 0.0)  # ... of the current step
    stop_at: int | None = None  # frame the planned stop began
    history: list[tuple[float, float]] = field(default_factory=list)  # chosen steps, for tests and logs

    @property
    def stopped(self) -> bool:
        return self.stop_at is not None


def choose_step(st: StepperState, fam: StepFamily, cfg: StepperConfig, points: np.ndarray, s_vertex: np.ndarray,
                s: float, xy: np.ndarray, yaw: float) -> None:
    """At a step boundary: the next step's length and turn from the body at ``xy`` facing ``yaw`` and its path
    projection ``s`` (or the planned stop, once back in place near the goal on a right-foot step)."""
    goal = points[-1]
    length = float(s_vertex[-1])
    s = max(s, project(points, s_vertex, xy, s, 1.5).s)
    to_goal = float(np.hypot(*(goal - xy)))
    # Distance still to walk: along the path, or straight to the goal on the last metre (a closed course's
    # goal lies near its start, which must not stop the walk).
    left = to_goal if length - s < 1.0 else length - s
    st.prev = st.new
    j = (st.k - fam.k_init) // fam.per_step  # this step's index (even: the right foot swings)
    at_end = left < cfg.stop_m
    if at_end and st.prev[0] < 1e-3 and abs(st.prev[1]) < 1e-3 and j % 2 == 0:
        st.stop_at = st.k
        return
    if at_end:
        st.new = (0.0, 0.0)
    else:
        aim = point_at(points, s_vertex, min(s + cfg.lookahead_m, length)) if left > cfg.lookahead_m else goal
        err = wrap_angle(math.atan2(aim[1] - xy[1], aim[0] - xy[0]) - yaw)
        if abs(err) > cfg.turn_in_place_rad:
            st.new = (0.0, float(np.clip(err, -cfg.turn_place_rad, cfg.turn_place_rad)))
        else:
            top = fam.max_step_m
            st.new = (min(top, st.prev[0] + 0.5 * top, max(left - cfg.stop_m / 2, 0.0)),
                      float(np.clip(err, -cfg.turn_walk_rad, cfg.turn_walk_rad)))
    st.history.append(st.new)


def advance(st: StepperState, fam: StepFamily, cfg: StepperConfig, points: np.ndarray, s_vertex: np.ndarray,
            s: float, xy: np.ndarray, yaw: float) -> None:
    """One control frame has passed: count it and choose at a step boundary (after the planned start)."""
    st.k += 1
    k_family = fam.k_init + cfg.start_steps * fam.per_step
    if st.stop_at is None and st.k >= k_family and (st.k - fam.k_init) % fam.per_step == 0:
        choose_step(st, fam, cfg, points, s_vertex, s, xy, yaw)


def step_params(st: StepperState, fam: StepFamily) -> tuple[float, float]:
    """(step length, turn) of frame ``st.k``: smoothstep from the last step's to the current one's."""
    a = ((st.k - fam.k_init) % fam.per_step) / fam.per_step
    a = a * a * (3.0 - 2.0 * a)
    return st.prev[0] + a * (st.new[0] - st.prev[0]), st.prev[1] + a * (st.new[1] - st.prev[1])


def targets(st: StepperState, fam: StepFamily, cfg: StepperConfig) -> np.ndarray:
    """PD targets (28,) of frame ``st.k``: start, blended family or stop (then standing)."""
    if st.stop_at is not None:
        i = st.k - st.stop_at
        return fam.stop[i] if i < len(fam.stop) else fam.stand
    if st.k < min(len(fam.start), fam.k_init + cfg.start_steps * fam.per_step):
        return fam.start[st.k]
    step_m, turn = step_params(st, fam)
    return fam.joints(fam.phase_at(st.k), step_m, turn)  # the cycle at the state's phase: targets one frame ahead


def speed(st: StepperState, fam: StepFamily) -> float:
    """The planned speed of frame ``st.k`` (step length per step time; 0 in the start and the stop) [m/s]."""
    if st.stop_at is not None or st.k < fam.k_init:
        return 0.0
    return step_params(st, fam)[0] / fam.step_s


def done(st: StepperState, fam: StepFamily) -> bool:
    """The planned stop has ended: standing."""
    return st.stop_at is not None and st.k - st.stop_at >= len(fam.stop)


def mid_walk_state(fam: StepFamily, cfg: StepperConfig, i: int) -> StepperState:
    """The step chooser's state for a body started in ``fam``'s mid-walk state ``i``: past the planned start,
    at the frame whose phase is the state's, walking that state's cycle."""
    period = 2 * fam.per_step
    k = fam.phase0 + float(fam.rsi_phase[i]) / (2.0 * math.pi) * period
    k_min = fam.k_init + cfg.start_steps * fam.per_step
    if k < k_min:
        k += math.ceil((k_min - k) / period) * period
    step = (float(fam.rsi_step[i, 0]), float(fam.rsi_step[i, 1]))
    return StepperState(k=int(round(k)), prev=step, new=step)
