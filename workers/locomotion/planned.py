"""A dynamically planned walking cycle: ZMP preview control, whole-body IK and an inverse-dynamics feed-forward.

The kinematic references the walk was trained on before (the procedural gait, the Fourier cycle fitted to
CMU walks) are not dynamically consistent: nothing makes their centre of mass agree with their feet, and
the PD body falls from them within 0.9-1.5 s. This module plans a straight walk as a legged-robotics
controller would and turns it into the residual policy's reference:

1. footsteps on a line (``step_m`` long, ``step_s`` each, double support ``double_support_s``), a ZMP
   reference at the stance foot (moving between the feet in double support);
2. the centre of mass from the linear inverted pendulum by preview control (Kajita et al. 2003, with the
   integral action of Katayama et al. 1985): height ``pelvis_z``, ``preview_s`` of preview;
3. joint angles per control frame from :mod:`workers.motion.ik` (whole-body COM xy, pelvis height and
   orientation, both feet flat at their planned positions, swing feet on cycloids ``swing_height_m`` high);
4. per frame the joint torques that realise the planned motion: floating-base inverse dynamics
   (``mj_inverse`` with the constraints off), the stance foot's contact wrench (both feet's, split by the
   ZMP's position between them) solved so that the free root needs no force; the PD targets become
   q + τ / k_p (position actuators), with the targets one control step ahead;
5. the steady-state cycles of that plan, phase-indexed by the convention of :mod:`workers.locomotion.cycle`
   (phase 0 when the left hip passes the right one), fitted as a Fourier series (:class:`GaitCycle`) and
   returned with their body states (pose, velocity, phase) for reference-state initialisation.

Measured (``models/walk/NOTES.md``, session 9): the looped cycle of 0.3 m / 0.5 s steps walks 4.9-5.3 m open
loop before it falls (8-9 s), where the CMU cycle falls after 0.9-1.5 s.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np
import scipy.linalg as sla

from workers.body import JOINT_NAMES, NUM_JOINTS, BodyIndex, load_model
from workers.locomotion.cycle import GaitCycle, basis
from workers.locomotion.rsi import StartStates
from workers.motion import ComTask, IKConfig, IKSolver, OrientationTask, PointTask, PostureTask

G = 9.81
_HL, _HR = JOINT_NAMES.index("hip_flex_l"), JOINT_NAMES.index("hip_flex_r")
_FOOT_OFFSET = np.array([0.035, 0.0, -0.08])  # sole point under the ankle in the foot body's frame [m]


@dataclass(frozen=True)
class PlannedGaitConfig:
    """A straight planned walk and the cycle taken from it."""

    step_m: float = 0.3  # step length [m]
    step_s: float = 0.5  # duration of one step [s]
    double_support_s: float = 0.12  # both feet down at the start of each step [s]
    pelvis_z: float = 0.90  # pelvis (and pendulum) height [m]
    half_width_m: float = 0.09  # lateral distance of each foot from the walking line [m]
    swing_height_m: float = 0.07  # apex of the swing foot [m]
    preview_s: float = 1.6  # preview horizon of the COM controller [s]
    steps: int = 16  # steps of the plan the cycle is taken from
    first_cycle_step: int = 4  # the steady-state cycles start at this step ...
    cycles: int = 4  # ... and this many cycles (two steps each) are fitted
    harmonics: int = 8  # Fourier harmonics of the fitted cycle
    lead_frames: int = 1  # the targets run this many control frames ahead of the state they belong to
    turn_rad: float = 0.0  # heading change per step, positive to the left [rad]; 0 = the straight walk

    def __post_init__(self) -> None:
        if not 0.0 <= self.step_m <= 0.8:
            raise ValueError(f"planned gait: step_m must be in [0, 0.8] m, got {self.step_m}")
        if not 0.2 <= self.step_s <= 1.5 or not 0.0 < self.double_support_s < self.step_s:
            raise ValueError(f"planned gait: need 0.2 <= step_s <= 1.5 s and 0 < double_support_s < step_s, got "
                             f"{self.step_s}, {self.double_support_s}")
        if self.first_cycle_step + 2 * self.cycles > self.steps - 1:
            raise ValueError("planned gait: first_cycle_step + 2 * cycles must leave the plan's last step out")
        if not abs(self.turn_rad) <= 0.8:
            raise ValueError(f"planned gait: turn_rad must be within ±0.8 rad per step, got {self.turn_rad}")

    @property
    def speed_mps(self) -> float:
        return self.step_m / self.step_s


@dataclass(frozen=True)
class Plan:
    """A planned straight walk at the physics rate."""

    t: np.ndarray  # (n,) time [s]
    com: np.ndarray  # (n, 2) centre of mass xy [m]
    zmp: np.ndarray  # (n, 2) zero-moment point [m]
    foot_l: np.ndarray  # (n, 3) left sole point [m]
    foot_r: np.ndarray  # (n, 3) right sole point [m]
    t_init: float  # standing time before the first step [s]
    yaw_l: np.ndarray | None = None  # (n,) left foot heading [rad]; None = 0 (the straight walk)
    yaw_r: np.ndarray | None = None  # (n,) right foot heading [rad]

    def yaws(self, i: int) -> tuple[float, float, float]:
        """Left foot, right foot and pelvis heading at sample ``i`` [rad] (the pelvis between the feet)."""
        if self.yaw_l is None or self.yaw_r is None:
            return 0.0, 0.0, 0.0
        yl, yr = float(self.yaw_l[i]), float(self.yaw_r[i])
        return yl, yr, 0.5 * (yl + yr)


def preview_gains(zc: float, dt: float, n_prev: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray,
                                                               np.ndarray]:
    """Cart-table model (jerk input) and its optimal preview controller with integral action.

    Returns (A, B, C, K_i, K_x, preview gains (n_prev,)) for state x = (c, ċ, c̈) of one horizontal axis."""
    a = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([[dt ** 3 / 6], [dt * dt / 2], [dt]])
    c = np.array([[1.0, 0.0, -zc / G]])
    aa = np.block([[np.eye(1), c @ a], [np.zeros((3, 1)), a]])
    ba = np.vstack([c @ b, b])
    q = np.diag([1.0, 0.0, 0.0, 0.0])
    r = np.array([[1e-6]])
    p = sla.solve_discrete_are(aa, ba, q, r)
    k = np.linalg.solve(r + ba.T @ p @ ba, ba.T @ p @ aa)
    ki, kx = float(k[0, 0]), k[0, 1:]
    ac = aa - ba @ k
    x = -ac.T @ p @ np.array([[1.0], [0.0], [0.0], [0.0]])
    gp = [-ki]
    for _ in range(1, n_prev):
        gp.append(float(np.linalg.solve(r + ba.T @ p @ ba, ba.T @ x)[0, 0]))
        x = ac.T @ x
    return a, b, c, ki, kx, np.array(gp)


def plan_walk(cfg: PlannedGaitConfig, dt: float = 1.0 / 120.0, t_init: float = 0.8, t_end: float = 1.5) -> Plan:
    """Footsteps, ZMP, COM and sole trajectories of a walk from standing (both feet at x 0, facing +x): along
    +x when ``cfg.turn_rad`` is 0, else on an arc turning ``turn_rad`` per step (in place when ``step_m`` is 0).

    The walking frame advances ``step_m`` and turns ``turn_rad`` per step (half of both at the first and last
    step); each step puts the swing foot ``half_width_m`` beside the frame's centre line, turned to its heading."""
    w = cfg.half_width_m
    pos = {0: np.array([0.0, w]), 1: np.array([0.0, -w])}
    yaw = {0: 0.0, 1: 0.0}
    seq = []  # (swing side, from, to, yaw from, yaw to); the right foot (1) steps first
    centre, heading, side = np.zeros(2), 0.0, 1
    for k in range(cfg.steps):
        frac = 1.0 if 0 < k < cfg.steps - 1 else 0.5
        mid = heading + 0.5 * frac * cfg.turn_rad
        centre = centre + frac * cfg.step_m * np.array([math.cos(mid), math.sin(mid)])
        heading += frac * cfg.turn_rad
        lateral = w if side == 0 else -w
        to = centre + lateral * np.array([-math.sin(heading), math.cos(heading)])
        seq.append((side, pos[side].copy(), to, yaw[side], heading))
        pos[side], yaw[side] = to, heading
        side = 1 - side
    plan = plan_steps(seq, {0: np.array([0.0, w]), 1: np.array([0.0, -w])}, cfg, dt, t_init, t_end)
    if cfg.turn_rad == 0.0:  # the straight walk keeps its plan exactly as before
        return dataclasses.replace(plan, yaw_l=None, yaw_r=None)
    return plan


#: One step: (swing side 0 = left / 1 = right, from xy, to xy, heading from, heading to) [m, rad].
Step = tuple[int, np.ndarray, np.ndarray, float, float]


def plan_steps(seq: list[Step], start: dict[int, np.ndarray], cfg: PlannedGaitConfig, dt: float = 1.0 / 120.0,
               t_init: float = 0.8, t_end: float = 1.5, start_yaw: float = 0.0) -> Plan:
    """ZMP, COM and sole trajectories of the footstep sequence ``seq`` from standing with the feet at
    ``start`` (side -> xy) facing ``start_yaw``: ``t_init`` standing, ``cfg.step_s`` per step (double support
    ``cfg.double_support_s`` first, then the swing foot on a cycloid ``swing_height_m`` high, turning with
    the same profile), ``t_end`` standing after the last step; the COM by preview control at ``pelvis_z``."""
    n = int(round((t_init + len(seq) * cfg.step_s + t_end) / dt))
    t = np.arange(n) * dt
    zmp = np.zeros((n, 2))
    fl = np.zeros((n, 3))
    fr = np.zeros((n, 3))
    yl = np.full(n, start_yaw)
    yr = np.full(n, start_yaw)
    n_steps = len(seq)
    for i in range(n):
        ti = t[i]
        if ti < t_init:
            zmp[i] = 0.5 * (start[0] + start[1])
            fl[i, :2], fr[i, :2] = start[0], start[1]
            continue
        k = int((ti - t_init) // cfg.step_s)
        p = {0: start[0].copy(), 1: start[1].copy()}
        y = {0: start_yaw, 1: start_yaw}
        for j in range(min(k, n_steps)):
            p[seq[j][0]], y[seq[j][0]] = seq[j][2], seq[j][4]
        if k >= n_steps:
            zmp[i] = 0.5 * (p[0] + p[1])
            fl[i, :2], fr[i, :2] = p[0], p[1]
            yl[i], yr[i] = y[0], y[1]
            continue
        tau = ti - t_init - k * cfg.step_s
        swing, frm, to, y_from, y_to = seq[k]
        stance = p[1 - swing]
        if tau < cfg.double_support_s:
            a = tau / cfg.double_support_s
            prev = frm if k > 0 else 0.5 * (p[0] + p[1])
            zmp[i] = (1 - a) * prev + a * stance
            sw, h, y_sw = frm.copy(), 0.0, y_from
        else:
            zmp[i] = stance
            s = (tau - cfg.double_support_s) / (cfg.step_s - cfg.double_support_s)
            prog = s - math.sin(2 * math.pi * s) / (2 * math.pi)
            sw = frm + (to - frm) * prog
            h = cfg.swing_height_m * math.sin(math.pi * s)
            y_sw = y_from + (y_to - y_from) * prog
        moving, standing = np.array([*sw, h]), np.array([*stance, 0.0])
        if swing == 0:
            fl[i], fr[i] = moving, standing
            yl[i], yr[i] = y_sw, y[1]
        else:
            fr[i], fl[i] = moving, standing
            yr[i], yl[i] = y_sw, y[0]
    n_prev = int(cfg.preview_s / dt)
    a, b, c, ki, kx, gp = preview_gains(cfg.pelvis_z, dt, n_prev)
    zpad = np.vstack([zmp, np.repeat(zmp[-1:], n_prev, 0)])
    com = np.zeros((n, 2))
    state = np.zeros((3, 2))
    state[0] = zmp[0]
    e = np.zeros(2)
    for i in range(n):
        e += (c @ state)[0] - zmp[i]
        u = -ki * e - kx @ state - gp @ zpad[i + 1:i + 1 + n_prev]
        state = a @ state + b @ u[None, :]
        com[i] = state[0]
    return Plan(t, com, zmp, fl, fr, t_init, yl, yr)


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def gait_tasks(model: mujoco.MjModel, idx: BodyIndex, com_xy: np.ndarray, pelvis_z: float, foot_l: np.ndarray,
               foot_r: np.ndarray, yaws: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> list:
    """IK tasks of one frame: COM xy, pelvis height and orientation, both feet flat at their sole targets,
    the arms and trunk near a relaxed posture (legs nearly free); ``yaws``: left foot, right foot, pelvis
    heading [rad]."""
    post = np.zeros(NUM_JOINTS)
    post[JOINT_NAMES.index("elbow_l")] = post[JOINT_NAMES.index("elbow_r")] = 0.3
    jw = np.array([0.01 if n.startswith(("hip", "knee", "ankle")) else 1.0 for n in JOINT_NAMES])
    bl, br = model.body(idx.prefix + "foot_l").id, model.body(idx.prefix + "foot_r").id
    ahead = np.array([_FOOT_OFFSET[0], 0.0, 0.0])
    rl, rr, rp = (_rz(y) for y in yaws)
    return [
        ComTask(np.array([com_xy[0], com_xy[1], 0.0]), 1000.0),
        PointTask(idx.root_body, np.zeros(3), np.array([0.0, 0.0, pelvis_z]), 1000.0, (False, False, True)),
        OrientationTask(idx.root_body, rp, 300.0),
        PointTask(bl, _FOOT_OFFSET, foot_l + rl @ ahead, 3000.0),
        PointTask(br, _FOOT_OFFSET, foot_r + rr @ ahead, 3000.0),
        OrientationTask(bl, rl, 300.0),
        OrientationTask(br, rr, 300.0),
        PostureTask(post, 1.0, jw),
    ]


def ik_frames(model: mujoco.MjModel, idx: BodyIndex, plan: Plan, pelvis_z: float, every: int = 4) -> np.ndarray:
    """Whole-body poses (frames, nq) of every ``every``-th plan sample (the control rate), each IK solve
    warm-started from the previous frame."""
    data = mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    data.qpos[2] = 0.95
    ik = IKSolver(model, idx, IKConfig(max_iters=30))
    out = []
    for i in range(0, len(plan.t), every):
        ik.solve(data, gait_tasks(model, idx, plan.com[i], pelvis_z, plan.foot_l[i], plan.foot_r[i], plan.yaws(i)))
        out.append(data.qpos.copy())
    return np.array(out)


def frame_velocities(model: mujoco.MjModel, q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference velocities and accelerations (n, nv) of poses ``q`` (n, nq) ``dt`` apart."""
    n = len(q)
    v = np.zeros((n, model.nv))
    for i in range(n):
        a, b = max(i - 1, 0), min(i + 1, n - 1)
        if a != b:
            mujoco.mj_differentiatePos(model, v[i], dt * (b - a), q[a], q[b])
    return v, np.gradient(v, dt, axis=0)


def support_shares(lift_l: float, lift_r: float, zmp: np.ndarray, pl: np.ndarray, pr: np.ndarray) -> tuple[float, float]:
    """Share of the load on (left, right): a lifted foot carries none; in double support the ZMP's position
    between the feet splits it."""
    if lift_l > 1e-6:
        return 0.0, 1.0
    if lift_r > 1e-6:
        return 1.0, 0.0
    d = pr - pl
    s = float(np.clip(np.dot(zmp - pl, d) / max(float(np.dot(d, d)), 1e-9), 0.0, 1.0))
    return 1.0 - s, s


def feedforward_torques(model: mujoco.MjModel, data: mujoco.MjData, idx: BodyIndex, q: np.ndarray, v: np.ndarray,
                        a: np.ndarray, shares: tuple[float, float]) -> np.ndarray:
    """Hinge torques (28,) [N·m] that realise (q, v, a) with the feet carrying the free root's wrench.

    ``model`` must have its constraints disabled (contacts and limits play no part in the plan)."""
    data.qpos[:] = q
    data.qvel[:] = v
    data.qacc[:] = a
    mujoco.mj_inverse(model, data)
    tau = data.qfrc_inverse.copy()  # M a + c - passive forces
    rows, weights = [], []
    for name, w in zip(("foot_l", "foot_r"), shares, strict=True):
        if w <= 1e-3:
            continue
        jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jp, jr, idx.sites[name])
        rows.append(np.vstack([jp, jr]))
        weights.append(w)
    jac = np.vstack(rows)
    r0 = idx.qvel_root
    jroot = jac[:, r0:r0 + 6]
    winv = np.diag(np.repeat(np.array(weights), 6))
    # Least weighted norm wrench with J_root^T w = τ_root (the root is unactuated).
    lam = np.linalg.solve(jroot.T @ winv @ jroot + 1e-9 * np.eye(6), tau[r0:r0 + 6])
    tau = tau - jac.T @ (winv @ jroot @ lam)
    return tau[idx.qvel_joints]


def planned_frames(cfg: PlannedGaitConfig, model: mujoco.MjModel | None = None
                   ) -> tuple[Plan, np.ndarray, np.ndarray, np.ndarray]:
    """The plan, its control-rate poses (n, nq) and velocities (n, nv), and the PD targets (n, 28) with the
    feed-forward (clipped to the actuators' force ranges), not yet shifted by the lead."""
    plan = plan_walk(cfg, dt=CONTROL_DT / 4)
    q, v, targets = plan_targets(plan, cfg.pelvis_z, model)
    return plan, q, v, targets


#: Control step of the walk [s] (4 physics steps of 1/120 s).
CONTROL_DT = 4.0 / 120.0


def plan_targets(plan: Plan, pelvis_z: float, model: mujoco.MjModel | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Control-rate poses (n, nq), velocities (n, nv) and PD targets with the inverse-dynamics feed-forward
    (n, 28) of a plan sampled at a quarter of the control step."""
    model = model if model is not None else load_model()
    idx = BodyIndex.from_model(model)
    dt_ctrl = CONTROL_DT
    q = ik_frames(model, idx, plan, pelvis_z)
    v, acc = frame_velocities(model, q, dt_ctrl)
    inv = load_model()
    inv.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    inv_data = mujoco.MjData(inv)
    kp = model.actuator_gainprm[idx.ctrl, 0]
    lo, hi = model.actuator_forcerange[idx.ctrl, 0], model.actuator_forcerange[idx.ctrl, 1]
    targets = np.empty((len(q), NUM_JOINTS))
    for i in range(len(q)):
        j = 4 * i
        shares = support_shares(plan.foot_l[j, 2], plan.foot_r[j, 2], plan.zmp[j], plan.foot_l[j, :2], plan.foot_r[j, :2])
        tau = feedforward_torques(inv, inv_data, idx, q[i], v[i], acc[i], shares)
        targets[i] = q[i, 7:] + np.clip(tau, lo, hi) / kp
    return q, v, targets


def _hip_crossings(q: np.ndarray, k0: int, k1: int, per_step: int, cycles: int) -> np.ndarray:
    """Sub-frame times of the upward left-hip crossings around the fitted frames [control frames]."""
    x = q[:, 7 + _HL] - q[:, 7 + _HR]
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    up = up[(up >= k0 - 2 * per_step) & (up <= k1 + 2 * per_step)]
    if len(up) < cycles:
        raise ValueError("planned gait: too few left-hip crossings in the steady state; is step_m > 0?")
    return up + (-x[up]) / (x[up + 1] - x[up])


#: Step length of the straight walk whose left-hip crossings fix the phase of turning and in-place cycles [m].
PHASE_STEP_M = 0.3


def phase_offset(cfg: PlannedGaitConfig) -> float:
    """Frames from the start of the first fitted step to the straight walk's left-hip crossing (modulo a cycle)
    for ``cfg``'s footstep timing: the phase origin of turning and in-place cycles of that timing."""
    per_step = int(round(cfg.step_s * 30))
    straight = dataclasses.replace(cfg, turn_rad=0.0, step_m=cfg.step_m if cfg.step_m > 0.0 else PHASE_STEP_M)
    plan, q, _, _ = planned_frames(straight)
    k0 = int(round((plan.t_init + cfg.first_cycle_step * cfg.step_s) * 30))
    t_s = _hip_crossings(q, k0, k0 + 2 * per_step * cfg.cycles, per_step, cfg.cycles)
    return float(np.median(np.mod(t_s - k0, 2 * per_step)))


def planned_cycle(cfg: PlannedGaitConfig | None = None, by_timing: bool = False,
                  offset: float | None = None) -> tuple[GaitCycle, StartStates]:
    """The steady-state cycle of the planned walk as a :class:`GaitCycle` of PD targets (its ``stand``: the
    plan's standing targets with their static feed-forward, which the reference blends from at low speed)
    and its body states (for reference-state initialisation).

    A straight walk's phase comes from its own left-hip crossings (:mod:`workers.locomotion.cycle`). A
    turning or in-place walk has the same footstep timing; its phase is the straight walk's at the same time
    in the step sequence (an in-place walk has no hip crossings), so every cycle of one timing shares a phase
    and their joints can be blended; ``by_timing`` gives a straight walk that timing-based phase too. ``offset``:
    :func:`phase_offset` of ``cfg``'s timing, when the caller has it (planned once for a family of cycles)."""
    cfg = cfg or PlannedGaitConfig()
    plan, q, v, targets = planned_frames(cfg)
    per_step = int(round(cfg.step_s * 30))
    k0 = int(round((plan.t_init + cfg.first_cycle_step * cfg.step_s) * 30))
    k1 = k0 + 2 * per_step * cfg.cycles
    if cfg.turn_rad == 0.0 and cfg.step_m > 0.0 and not by_timing:
        t_up = _hip_crossings(q, k0, k1, per_step, cfg.cycles)
    else:
        if offset is None:
            offset = phase_offset(cfg)
        t_up = k0 + offset + 2 * per_step * np.arange(-2, cfg.cycles + 2, dtype=np.float64)
    frames = np.arange(k0, k1, dtype=np.float64)
    phase = 2.0 * math.pi * np.interp(frames, t_up, np.arange(len(t_up), dtype=np.float64))
    lead = cfg.lead_frames
    fit_targets = targets[k0 + lead:k1 + lead]
    coeffs, *_ = np.linalg.lstsq(basis(phase, cfg.harmonics), fit_targets, rcond=None)
    period = float(np.median(np.diff(t_up))) / 30.0
    stand = targets[lead].copy()  # standing in the plan's initial pose, with its static feed-forward
    cycle = GaitCycle(coeffs, period, cfg.speed_mps, stand)
    sl = slice(k0, k1)
    starts = StartStates(q[sl].copy(), v[sl].copy(), np.mod(phase, 2.0 * math.pi), np.hypot(v[sl, 0], v[sl, 1]))
    return cycle, starts
