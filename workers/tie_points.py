"""Tie by tie (issue #15, item 2): a work area's individual tie points, reached and tied one after another.

A tying episode in this mode holds ``count`` tie points laid out as a small grid around the area's
centre, with the rebar spacing between neighbours: in the horizontal plane (depth × lateral) for slab
and table heights, in the vertical plane (height × lateral) for walls (work height from
``vertical_from_m``). The worker ties them in serpentine order. A tie advances only while the **tool
hand** is within ``reach_tol_m`` of the point and the **holding hand** (the other one, on the bar or
the wire) is inside the work-area box around it, the seed paper's both-hands-in-area rule made
specific; it is done after the tool's ``cycle_s`` of such time. Then the next point becomes the target.
The time per tie is therefore reach + cycle, measured in the physics, and depends on the height and
the spacing.

Pure value types and arithmetic; the skill env (:mod:`workers.skill_env`) owns the episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from workers import kernel
from workers.body import JOINT_NAMES, NUM_JOINTS, BodyIndex
from workers.tasks import TaskRewardConfig

ToolHand = Literal["left", "right"]
TrunkMode = Literal["twist", "twist_bend"]


@dataclass(frozen=True)
class TiePointsConfig:
    """Tie-by-tie episodes of a tying skill."""

    count: tuple[int, int] = (1, 4)  # tie points per episode, drawn uniformly from [low, high] [1]
    spacing_m: tuple[float, float] = (0.10, 0.20)  # distance between neighbouring tie points, drawn per episode [m]
    cycle_s: tuple[float, float] = (0.8, 2.5)  # the tool's cycle per tie, drawn per episode (training) [s]
    reach_tol_m: float = 0.03  # the tool hand within this of the point ties it [m]
    tool_hand: ToolHand = "right"  # the hand holding the tying tool; the other one holds the bar
    vertical_from_m: float = 1.0  # work heights from here lay the points in a vertical face (walls) [m]
    w_tie: float = 2.0  # one-step bonus when a tie is finished, times ω^T [1]
    reach_allow_s: float = 2.0  # per tie, added to the episode's time budget beside the cycle [s]
    reach_reference: bool = True  # add the IK reach of the current point to the reference (reach_offsets)
    reach_tau_s: float = 0.2  # time constant with which the reference moves to the next point's reach [s]
    reach_gravity: bool = False  # the reach offsets also hold the upper body against gravity (τ_g / k_p)
    reach_feedback_per_s: float = 0.0  # closed-loop reach: integral gain of the arms' task-space feedback [1/s]; 0 = open loop
    reach_feedback_damping_m: float = 0.05  # damping of its least-squares step [m]
    reach_feedback_trunk: TrunkMode = "twist"  # trunk joints the tool arm's closed loop may add (ReachFeedback)
    reach_retract_tau_s: float | None = None  # time constant of the arms' return once every tie is done [s];
    # None = reach_tau_s (models trained before the field existed)

    def retract_tau_s(self, all_done: bool) -> float:
        """Time constant of the reach offsets now: :attr:`reach_retract_tau_s` once every tie is done (when set),
        else :attr:`reach_tau_s` [s]."""
        if all_done and self.reach_retract_tau_s is not None:
            return self.reach_retract_tau_s
        return self.reach_tau_s

    def __post_init__(self) -> None:
        lo, hi = self.count
        if not 1 <= lo <= hi <= 9:
            raise ValueError(f"ties.count must satisfy 1 <= low <= high <= 9, got {self.count}")
        if not 0.0 < self.spacing_m[0] <= self.spacing_m[1] <= 0.5:
            raise ValueError(f"ties.spacing_m must satisfy 0 < low <= high <= 0.5 m, got {self.spacing_m}")
        if not 0.0 < self.cycle_s[0] <= self.cycle_s[1]:
            raise ValueError(f"ties.cycle_s must satisfy 0 < low <= high, got {self.cycle_s}")
        if not 0.0 < self.reach_tol_m <= 0.2:
            raise ValueError(f"ties.reach_tol_m must be in (0, 0.2] m, got {self.reach_tol_m}")
        if not 0.0 <= self.reach_feedback_per_s <= 100.0:
            raise ValueError(f"ties.reach_feedback_per_s must be in [0, 100] 1/s, got {self.reach_feedback_per_s}")
        if self.reach_feedback_trunk not in ("twist", "twist_bend"):
            raise ValueError(f"ties.reach_feedback_trunk must be 'twist' or 'twist_bend', got {self.reach_feedback_trunk!r}")
        if self.reach_retract_tau_s is not None and not self.reach_retract_tau_s > 0.0:
            raise ValueError(f"ties.reach_retract_tau_s must be > 0 s (or unset), got {self.reach_retract_tau_s}")
        if not 0.0 < self.reach_feedback_damping_m <= 1.0:
            raise ValueError(f"ties.reach_feedback_damping_m must be in (0, 1] m, got {self.reach_feedback_damping_m}")

    @property
    def tool_index(self) -> int:
        """Index of the tool hand in (hand_l, hand_r)."""
        return 1 if self.tool_hand == "right" else 0


def grid_shape(count: int) -> tuple[int, int]:
    """(rows, columns) of a patch of ``count`` ties: up to 3 in a lateral row, then a second row."""
    cols = min(count, 3) if count != 4 else 2
    return math.ceil(count / cols), cols


def layout(center: np.ndarray, count: int, spacing: float, vertical: bool) -> np.ndarray:
    """Tie points (count, 3) [m] around ``center`` (3,), in the frame of a worker facing +x.

    Columns run laterally (y); rows run in depth (x) on a horizontal mat, in height (z) on a vertical face.
    The order is serpentine (row by row, alternating direction), so consecutive points are neighbours.
    """
    rows, cols = grid_shape(count)
    pts: list[np.ndarray] = []
    for i in range(rows):
        js = list(range(cols)) if i % 2 == 0 else list(range(cols - 1, -1, -1))
        for j in js:
            if len(pts) == count:
                break
            lateral = (j - (cols - 1) / 2.0) * spacing
            across = ((rows - 1) / 2.0 - i) * spacing  # the first row is the far one (x) / the top one (z)
            d = np.array([across, lateral, 0.0]) if not vertical else np.array([0.0, lateral, across])
            pts.append(np.asarray(center, dtype=np.float64) + d)
    return np.array(pts)


@dataclass
class TieSequence:
    """The ties of one episode and how far they are (mutable episode state)."""

    points: np.ndarray  # (K, 3) tie points, world frame [m]
    cycle_s: float  # the tool's cycle per tie [s]
    index: int = 0  # the tie being worked on (== K when all are done)
    progress: float = 0.0  # of the current tie [0-1]
    done_at: list[float] = field(default_factory=list)  # elapsed episode time at each finished tie [s]

    @property
    def count(self) -> int:
        return int(self.points.shape[0])

    @property
    def all_done(self) -> bool:
        return self.index >= self.count

    @property
    def current(self) -> np.ndarray:
        """The tie point being worked on (the last one once all are done), (3,) [m]."""
        return self.points[min(self.index, self.count - 1)]

    @property
    def fraction(self) -> float:
        """Share of the area's tying done, counting the current tie's progress [0-1]."""
        return min(1.0, (self.index + self.progress) / self.count)

    def advance(self, working: bool, dt: float, elapsed: float) -> bool:
        """Advance the current tie by ``dt`` if ``working``; True when a tie was finished in this step."""
        if self.all_done or not working:
            return False
        self.progress = min(1.0, self.progress + dt / self.cycle_s)
        if self.progress < 1.0 - 1e-12:
            return False
        self.index += 1
        self.progress = 0.0
        self.done_at.append(elapsed)
        return True


#: Where the holding hand goes in the reach reference: this far from the tie point, on its own side [m]
#: (assumption: a hand's width beside the intersection, holding the bar or the wire; no published figure found).
HOLD_OFFSET_M = 0.08
#: Joints the reach reference may change (arms, trunk, neck); legs and ankles keep the reference's stance.
_REACH_PREFIXES = ("abdomen", "neck", "shoulder", "elbow", "wrist")


def reach_offsets(model: mujoco.MjModel, data: mujoco.MjData, hold_qpos: np.ndarray, points: np.ndarray,
                  tool: int, gravity: bool = False) -> np.ndarray:
    """Joint offsets (K, NUM_JOINTS) [rad] that move the reference's tie pose to each tie point (K, 3).

    Solved by :mod:`workers.motion.ik` on the kinematic pose ``hold_qpos`` (35,) with the root and legs
    held: the tool hand's site on the point, the holding hand :data:`HOLD_OFFSET_M` beside it on its own
    side, arms and trunk otherwise near the reference pose. Points are in ``hold_qpos``'s frame. The
    skill adds the offset of the current point to the reference (the kinematic part of the reach); the
    learned residual corrects it in the physics. ``data`` is scratch space for the solver. With ``gravity``
    each offset also holds its pose against gravity under the PD actuators (``τ_g / k_p`` on the arms,
    neck and trunk, which carry no contact): without it the arms sag 2-3 cm, the size of the tie tolerance.
    """
    from workers.motion import IKConfig, IKSolver, OrientationTask, PointTask, PostureTask, Task

    idx = BodyIndex.from_model(model)
    solver = IKSolver(model, idx, IKConfig(max_iters=30))
    joints = np.asarray(hold_qpos[7:], dtype=np.float64)
    movable = np.array([n.startswith(_REACH_PREFIXES) for n in JOINT_NAMES])
    weights = np.where(movable, 0.05, 1e4)
    weights[[JOINT_NAMES.index(n) for n in ("abdomen_x", "abdomen_z")]] = 0.5  # lean little, twist little
    sites = (idx.sites["hand_l"], idx.sites["hand_r"])
    yaw = hold_qpos[3:7]
    root_rot = np.zeros(9)
    mujoco.mju_quat2Mat(root_rot, yaw)
    side = root_rot.reshape(3, 3)[:, 1]  # the body's left in the reference frame
    out = np.zeros((points.shape[0], NUM_JOINTS))
    for k, p in enumerate(np.asarray(points, dtype=np.float64)):
        data.qpos[:] = hold_qpos
        hold_target = p + (HOLD_OFFSET_M if tool == 1 else -HOLD_OFFSET_M) * side
        targets = (hold_target, p) if tool == 1 else (p, hold_target)
        tasks: list[Task] = [PointTask(int(model.site_bodyid[sid]), model.site_pos[sid].copy(), np.asarray(t), 1000.0)
                             for sid, t in zip(sites, targets, strict=True)]
        tasks += [PointTask(idx.root_body, np.zeros(3), np.asarray(hold_qpos[:3]), 1e5),
                  OrientationTask(idx.root_body, root_rot.reshape(3, 3).copy(), 1e5),
                  PostureTask(joints, 1.0, weights)]
        solver.solve(data, tasks)
        out[k] = np.where(movable, data.qpos[idx.qpos_joints] - joints, 0.0)
        if gravity:  # hold the reached pose against gravity: target = q + τ_g(q) / k_p (upper body only)
            data.qvel[:] = 0.0
            mujoco.mj_forward(model, data)
            tau = data.qfrc_bias[idx.qvel_joints]
            kp = model.actuator_gainprm[idx.ctrl, 0]
            out[k] += np.where(movable, tau / kp, 0.0)
    return out


def holding_in_box(hand: np.ndarray, point: np.ndarray, half_size: tuple[float, float, float], yaw: float) -> bool:
    """The holding hand (3,) inside the work-area box around ``point`` (area frame turned by ``yaw``)."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy, dz = (float(hand[k] - point[k]) for k in range(3))
    hx, hy, hz = half_size
    return abs(c * dx + s * dy) <= hx and abs(-s * dx + c * dy) <= hy and abs(dz) <= hz


def tie_working(hands: np.ndarray, point: np.ndarray, cfg: TiePointsConfig, half_size: tuple[float, float, float],
                yaw: float) -> bool:
    """The tie rule: the tool hand within ``cfg.reach_tol_m`` of ``point`` and the holding hand in the work-area
    box around it. ``hands`` (2, 3) are (hand_l, hand_r) world positions [m]."""
    tool = hands[cfg.tool_index]
    d = math.sqrt(sum((float(tool[k]) - float(point[k])) ** 2 for k in range(3)))
    return d <= cfg.reach_tol_m and holding_in_box(hands[1 - cfg.tool_index], point, half_size, yaw)


def reach_step(delta: np.ndarray, offset: np.ndarray | None, all_done: bool, tau: float, lower0: float, tie0: float,
               dt: float, tau_s: float) -> None:
    """Advance the reach offset ``delta`` (28,) in place by one control step of ``dt`` [s].

    The goal is the current point's ``offset`` (None: no reach reference) weighted by the progress of the
    lowering (reference time ``tau`` from ``lower0`` to the tie phase's start ``tie0``), 0 once every tie
    is done; ``delta`` follows it with time constant ``tau_s``.
    """
    if offset is None:
        return
    w = 0.0 if all_done else min(1.0, max(0.0, (tau - lower0) / max(tie0 - lower0, 1e-9)))
    delta += (w * offset - delta) * min(1.0, dt / tau_s)


ARM_JOINTS: tuple[tuple[int, ...], tuple[int, ...]] = tuple(  # type: ignore[assignment]
    tuple(JOINT_NAMES.index(f"{j}_{side}") for j in ("shoulder_flex", "shoulder_abd", "shoulder_rot", "elbow", "wrist"))
    for side in "lr")  # (left, right) arm joints, JOINT_NAMES indices
TWIST_JOINT = JOINT_NAMES.index("abdomen_z")  # the trunk's twist, the tool arm's extra joint at its limits
BEND_JOINT = JOINT_NAMES.index("abdomen_y")  # the trunk's forward bend (the tool arm's reach at slab heights)
#: The tool arm's extra trunk joints in the closed loop: "twist" (session 8) takes the twist when an arm joint
#: is at a range end; "twist_bend" takes the twist and the forward bend then, and also when the arm's own step
#: leaves more than half the error while the hand is within :data:`STALL_WITHIN_M` of its target (a straight
#: arm at the end of its reach: no joint is at a limit, the step is ~0).
TRUNK_JOINTS: dict[str, tuple[int, ...]] = {"twist": (TWIST_JOINT,), "twist_bend": (TWIST_JOINT, BEND_JOINT)}
#: The trunk joins a stalled tool arm only for the last centimetres: ungated, it swung the trunk (bend -0.3,
#: twist 0.2 rad) during the long first reach of a patch and stalled ties in the site for up to 15 s
#: (session 9, `schedules/physics_tie_by_tie.yaml`); gated at 5 cm the slab points are still reached.
STALL_WITHIN_M = 0.05
_ARM_COLS = np.array(ARM_JOINTS, dtype=np.int64).reshape(-1)  # the kernel's (left, right) arm joints, flat
_TRUNK_COLS = {k: np.array(v, dtype=np.int64) for k, v in TRUNK_JOINTS.items()}


def hand_targets(point: np.ndarray, yaw: float, tool: int) -> np.ndarray:
    """Where the hands (hand_l, hand_r) go for a tie at ``point`` (3,) [m]: the tool hand on the point, the
    holding hand :data:`HOLD_OFFSET_M` beside it on its own side of a worker facing ``yaw`` (as
    :func:`reach_offsets` solves it)."""
    side = np.array([-math.sin(yaw), math.cos(yaw), 0.0])  # the worker's left
    out = np.empty((2, 3))
    out[tool] = point
    out[1 - tool] = point + (HOLD_OFFSET_M if tool == 1 else -HOLD_OFFSET_M) * side
    return out


def feedback_targets(point: np.ndarray, ties_left: bool, tau: float, tie0: float, yaw: float,
                     tool: int) -> np.ndarray | None:
    """The closed loop's hand targets now (:func:`hand_targets`), or None while it has none: before the
    reference clock reaches the tie posture (``tau`` < ``tie0``) and once no ties are left (the offset then
    decays). The one rule of the skill env's tie mode and the physics executor."""
    return hand_targets(point, yaw, tool) if ties_left and tau >= tie0 - 1e-9 else None


@dataclass
class ReachFeedback:
    """Closed-loop reach: integral task-space feedback from the measured hands to the arms' PD targets.

    The reach offsets (:func:`reach_offsets`) are solved on the kinematic reference's pose; in the physics the
    body sits elsewhere (the learned residual leans, bends the knees, balances), so the open-loop reach
    misses the point by centimetres, the size of the tie tolerance (docs/tie_by_tie.md). This term closes
    the loop: each control step a damped least-squares step on each arm's joints (:data:`ARM_JOINTS`,
    the site Jacobian of the body as it is) toward its hand target, times ``gain · dt``, accumulates in
    :attr:`offset`, which is added to the PD targets, kept inside the joint ranges (anti-windup). Joints
    held at a range end drop out of the step, which is solved again on the others (for the tool arm with
    the trunk's twist; with ``trunk="twist_bend"`` with the twist and the forward bend, and also when the
    arm's own step leaves more than half the error, as a straight arm at the end of its reach does:
    :data:`TRUNK_JOINTS`). While there is no target (lowering, rising) the offset
    decays with ``tau_s``. It is the arms' servo, not a decision: which point, when, and the balance stay
    with the policy and the reference.
    """

    gain: float  # integral gain [1/s]
    damping: float  # damping of the least-squares step [m]
    tool: int = 1  # index of the tool hand in (hand_l, hand_r)
    trunk: TrunkMode = "twist"  # the tool arm's extra trunk joints (TRUNK_JOINTS) and when it takes them
    offset: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))  # accumulated joint offset [rad]
    _jac: np.ndarray | None = field(default=None, repr=False)

    @staticmethod
    def from_config(cfg: TiePointsConfig) -> ReachFeedback | None:
        """The closed loop a tie-by-tie skill declares (None: its reach is open loop)."""
        if cfg.reach_feedback_per_s <= 0:
            return None
        return ReachFeedback(cfg.reach_feedback_per_s, cfg.reach_feedback_damping_m, cfg.tool_index,
                             cfg.reach_feedback_trunk)

    def reset(self) -> None:
        self.offset[:] = 0.0

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, hand_sites: np.ndarray, qvel_joints: np.ndarray,
              targets: np.ndarray | None, joints: np.ndarray, ranges: np.ndarray, dt: float, tau_s: float) -> np.ndarray:
        """Advance one control step and return ``joints`` (28,) plus the offset [rad].

        ``targets`` (2, 3): the hands' world targets (None: no target, the offset decays); ``qvel_joints``
        the body's hinge dof addresses (28,), ``hand_sites`` its (hand_l, hand_r) site ids, ``ranges`` (28, 2).
        Runs in the native kernel (``workers._kernel.reach_feedback``); :meth:`apply_python` is the same
        algorithm in numpy (the kernel's test oracle).
        """
        if self._jac is None or self._jac.shape[1] != model.nv:
            self._jac = np.zeros((3, model.nv))
        kernel.reach_feedback(
            model._address, data._address, kernel.mujoco_function("mj_jacSite"),
            np.ascontiguousarray(hand_sites, dtype=np.int64), np.ascontiguousarray(qvel_joints, dtype=np.int64),
            _ARM_COLS, _TRUNK_COLS[self.trunk], None if targets is None else np.ascontiguousarray(targets, dtype=np.float64),
            np.ascontiguousarray(joints, dtype=np.float64), np.ascontiguousarray(ranges, dtype=np.float64), self.offset,
            self._jac, float(self.gain), float(self.damping), float(dt), float(tau_s), int(self.tool),
            STALL_WITHIN_M if self.trunk == "twist_bend" else 0.0)
        return joints + self.offset

    def apply_python(self, model: mujoco.MjModel, data: mujoco.MjData, hand_sites: np.ndarray,
                     qvel_joints: np.ndarray, targets: np.ndarray | None, joints: np.ndarray, ranges: np.ndarray,
                     dt: float, tau_s: float) -> np.ndarray:
        """:meth:`apply` in numpy, operation for operation (the native kernel's oracle in the tests)."""
        off = self.offset
        if targets is None:
            off *= 1.0 - min(1.0, dt / tau_s)
            return joints + off
        if self._jac is None or self._jac.shape[1] != model.nv:
            self._jac = np.zeros((3, model.nv))
        lam2 = self.damping * self.damping
        for arm in (0, 1):
            site = int(hand_sites[arm])
            mujoco.mj_jacSite(model, data, self._jac, None, site)
            cols = np.array(ARM_JOINTS[arm])
            jac = self._jac[:, qvel_joints[cols]]
            err = targets[arm] - data.site_xpos[site]
            step = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * np.eye(3), err)
            # A joint whose target sits at a range end and that the step pushes further out is dropped and the
            # step solved again on the others (a clamped joint would otherwise absorb the step: stuck at a limit).
            q = joints[cols] + off[cols]
            clamped = ((q <= ranges[cols, 0] + 1e-9) & (step < 0)) | ((q >= ranges[cols, 1] - 1e-9) & (step > 0))
            # For the tool arm the trunk's twist joins that re-solve: a point across the body (the tool hand to the
            # far side of a wall patch) is out of the arm's own range (docs/tie_by_tie.md).
            stalled = False
            if arm == self.tool and self.trunk == "twist_bend":
                resid = err - jac @ step
                e2 = float(err @ err)
                stalled = float(resid @ resid) > 0.25 * e2 and e2 < STALL_WITHIN_M * STALL_WITHIN_M
            if (clamped.any() and not clamped.all()) or stalled:
                free = ~clamped
                sub = jac[:, free]
                trunk = list(TRUNK_JOINTS[self.trunk])
                if arm == self.tool:
                    sub = np.hstack([sub, self._jac[:, qvel_joints[trunk]]])
                sol = sub.T @ np.linalg.solve(sub @ sub.T + lam2 * np.eye(3), err)
                step = np.zeros_like(step)
                step[free] = sol[:int(free.sum())]
                if arm == self.tool:
                    off[trunk] += self.gain * dt * sol[int(free.sum()):]
            off[cols] += self.gain * dt * step
        np.clip(joints + off, ranges[:, 0], ranges[:, 1], out=off)
        off -= joints
        return joints + off


def tie_reward_terms(root: np.ndarray, hands: np.ndarray, tool: int, point: np.ndarray, finished: bool,
                     completed: bool, cfg: TaskRewardConfig, w_tie: float) -> dict[str, float]:
    """Weighted task-reward terms in tie mode; they sum to the task part of the reward.

    Eq. 2-4 of the paper with the current tie point as x*: ``task_root`` (root term) and ``task_hands``
    (both hands, L = 0.5 m) as in :func:`workers.tasks.task_reward_terms`; ``task_precision`` is the narrow
    kernel on the **tool hand only** (the holding hand need not touch the point); ``task_tie`` is the
    one-step bonus ``ω^T · w_tie`` when a tie is finished; ``task_done`` = ω^T once every tie is done.
    """
    bonus = cfg.w_task * w_tie if completed else 0.0
    if finished:
        return {"task_root": 0.0, "task_hands": 0.0, "task_precision": 0.0, "task_tie": bonus, "task_done": cfg.w_task}
    tx, ty, tz = (float(v) for v in point)
    rx, ry, rz = (float(v) for v in root)
    r_root = math.exp(-cfg.a_root * ((tx - rx) ** 2 + (ty - ry) ** 2 + (tz - rz) ** 2)) / 2.0
    d2 = [(tx - x) ** 2 + (ty - y) ** 2 + (tz - z) ** 2 for x, y, z in np.asarray(hands).tolist()]
    r_hands = sum(math.exp(-cfg.a_hand * d) for d in d2) / 2.0
    r_precision = math.exp(-cfg.a_precision * d2[tool]) if cfg.w_precision else 0.0
    return {
        "task_root": cfg.w_task * cfg.w_root * r_root,
        "task_hands": cfg.w_task * cfg.w_hands * r_hands,
        "task_precision": cfg.w_task * cfg.w_precision * r_precision,
        "task_tie": bonus,
        "task_done": 0.0,
    }


#: Spacing assumed for an area whose footprint says nothing (a point area) [m] (assumption: mid-range of
#: common mat spacings, 0.10-0.20 m).
DEFAULT_SPACING_M = 0.15


# --- areas of many ties: patches worked from one stance each (the physics executor and the surrogate) ---

def area_spacing(footprint: tuple[float, float, float, float], ties: int, vertical: bool,
                 spacing_range: tuple[float, float]) -> float:
    """Spacing of an area's tie points [m]: from its footprint, clipped to the skill's trained range."""
    x0, y0, x1, y1 = footprint
    if vertical:
        length = math.hypot(x1 - x0, y1 - y0)
        s = length / max(1, math.ceil(ties / 2)) if length > 1e-6 else DEFAULT_SPACING_M
    else:
        area = (x1 - x0) * (y1 - y0)
        s = math.sqrt(area / ties) if area > 1e-9 else DEFAULT_SPACING_M
    return float(min(max(s, spacing_range[0]), spacing_range[1]))


def patch_offsets(ties: int, spacing: float, vertical: bool, per_patch: int) -> list[tuple[float, float, int]]:
    """(depth, lateral, ties) of each patch in the worker's frame at the area's tie point [m]: ⌈ties /
    per_patch⌉ patches on a grid (a row along a wall face), serpentine, one spacing between patches."""
    n = max(1, math.ceil(ties / per_patch))
    counts = [per_patch] * (n - 1) + [ties - per_patch * (n - 1)]
    pitch = grid_shape(per_patch)[1] * spacing  # the next patch starts one spacing beyond this one's last column
    nc = n if vertical else math.ceil(math.sqrt(n))
    nr = math.ceil(n / nc)
    out = []
    for k, count in enumerate(counts):
        r, j = divmod(k, nc)
        j = j if r % 2 == 0 else nc - 1 - j  # serpentine, so consecutive patches are neighbours
        out.append((((nr - 1) / 2.0 - r) * pitch, (j - (nc - 1) / 2.0) * pitch, count))
    return out


def shift_distance(ties: int, spacing: float, vertical: bool, per_patch: int) -> float:
    """Total length of the side steps between an area's consecutive patches [m]."""
    offs = patch_offsets(ties, spacing, vertical, per_patch)
    return float(sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(offs, offs[1:], strict=False)))
