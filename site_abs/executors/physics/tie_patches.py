"""Tie by tie in the physics executor: an area's ties as patches of tie points worked from one stance.

A tie-by-tie skill (:class:`workers.tie_points.TiePointsConfig` in its env config) ties up to
``count[1]`` points from one stance (a 2 × 2 patch, or a row), as it was trained. An area of N ties is
cut into ⌈N / count[1]⌉ patches on a grid over the area: across the mat (depth × lateral) for slabs and
tables, along the face for walls (work heights from ``vertical_from_m``). The worker lowers, ties the
patch point by point, rises, shifts its feet to the next patch (a kinematic side step at the gait speed,
its time counted) and lowers again. The spacing of the points is the area's (footprint area over ties
for mats, face length over ties per row for walls, two rows), clipped to the range the skill was trained
on.

The patch geometry (spacing, patch grid, side steps) is :mod:`workers.tie_points`, shared with the
surrogate; :class:`PatchWork` holds a job's patch state and is advanced by
:class:`site_abs.executors.physics.tying.TieJob`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import mujoco
import numpy as np

from workers.body import NUM_JOINTS, BodyIndex
from workers.motion import PHASE_ORDER, Reference
from workers.observation import observation
from workers.tie_points import (
    ReachFeedback,
    TiePointsConfig,
    TieSequence,
    feedback_targets,
    layout,
    patch_offsets,
    reach_offsets,
    reach_step,
    tie_working,
)


class TieArea(NamedTuple):
    """What a tie-by-tie job needs to know of its area."""

    ties: int  # ties in the area
    footprint: tuple[float, float, float, float]  # plan extent xmin, ymin, xmax, ymax [m]
    cycle_s: float  # the tool's cycle per tie [s]


@dataclass(frozen=True)
class Patch:
    """Tie points worked from one stance."""

    center_xy: tuple[float, float]  # where the reference's tie point is placed [m]
    points: np.ndarray  # (k, 3) world tie points [m]
    local: np.ndarray  # (k, 3) the same in the reference's frame (for the reach IK) [m]


def plan_patches(ref: Reference, tie_xy: tuple[float, float], yaw: float, ties: int, spacing: float,
                 vertical: bool, cfg: TiePointsConfig) -> list[Patch]:
    """The patches of an area of ``ties`` ties around ``tie_xy`` for a worker facing ``yaw`` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    tp = np.asarray(ref.tie_point, dtype=np.float64)
    out: list[Patch] = []
    for depth, lateral, count in patch_offsets(ties, spacing, vertical, cfg.count[1]):
        cx, cy = tie_xy[0] + c * depth - s * lateral, tie_xy[1] + s * depth + c * lateral
        local = layout(tp, count, spacing, vertical)
        rel = local[:, :2] - tp[:2]
        pts = np.column_stack([cx + c * rel[:, 0] - s * rel[:, 1], cy + s * rel[:, 0] + c * rel[:, 1], local[:, 2]])
        out.append(Patch((float(cx), float(cy)), pts, local))
    return out


def tie_by_tie(skills: Mapping[Any, Any], crew: Sequence[Any]) -> bool:
    """Whether the crew's humanoid skills tie tie by tie (all or none; a mix, or a tool without a cycle time,
    is refused: a ScenarioError naming the worker or tool and the fix)."""
    from site_abs.errors import ScenarioError

    humans = [w for w in crew if getattr(skills[w.skill_dir], "env_config", None) is not None]
    modes = {w.id: skills[w.skill_dir].env_config.ties is not None for w in humans}
    if not any(modes.values()):
        return False
    if not all(modes.values()):
        plain = ", ".join(sorted(k for k, v in modes.items() if not v))
        raise ScenarioError(f"workers {plain} tie one point per area while others tie tie by tie", field="crew",
                            fix="give every humanoid worker a tie-by-tie skill (e.g. models/rebar_tie_points) or none")
    for w in humans:
        if w.tool.cycle_s is None:
            raise ScenarioError(f"tool {w.tool.name!r} of worker {w.id} has no cycle_s; a tie-by-tie skill holds the "
                                "tool hand on the point for the tool's cycle", field="tools",
                                fix=f"add `cycle_s` (seconds per tie, the hand on the point) to tools.{w.tool.name}")
    return True


@dataclass
class PatchWork:
    """A tie-by-tie job's patches and where it stands in them (mutable)."""

    cfg: TiePointsConfig
    patches: list[Patch]
    cycle_s: float  # the tool's cycle per tie [s]
    ties: int  # ties of the area
    speed_mps: float = 1.0  # speed of the side step between patches (the executor's gait speed) [m/s]
    k: int = 0  # current patch
    before: int = 0  # ties finished in earlier patches
    seq: TieSequence | None = None  # the current patch's ties
    reach: np.ndarray | None = None  # (k, 28) reach offsets of the current patch's points [rad]
    delta: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))  # reach offset applied now [rad]
    elapsed: float = 0.0  # job time [s]
    working: bool = False  # the tie rule held after the last step
    feedback: ReachFeedback | None = None  # the arms' closed-loop reach (None: the skill's reach is open loop)

    def __post_init__(self) -> None:
        if self.feedback is None:
            self.feedback = ReachFeedback.from_config(self.cfg)

    @property
    def patch(self) -> Patch:
        return self.patches[self.k]

    @property
    def fraction(self) -> float:
        """The area's progress [0-1]: finished ties plus the current tie's share."""
        done = self.before + (self.seq.index + self.seq.progress if self.seq is not None else 0.0)
        return min(1.0, done / self.ties)

    @property
    def patch_fraction(self) -> float:
        """The current patch's progress [0-1], what the skill observes (as in training)."""
        return self.seq.fraction if self.seq is not None else 0.0

    def start_patch(self, model: mujoco.MjModel, ik_data: mujoco.MjData, ref: Reference, tau: float) -> None:
        """Begin the current patch: its tie sequence and reach offsets (IK on the reference's tie pose)."""
        p = self.patch
        self.seq = TieSequence(p.points.copy(), self.cycle_s)
        self.delta = np.zeros(NUM_JOINTS)
        if self.feedback is not None:
            self.feedback.reset()
        self.reach = None
        if self.cfg.reach_reference:
            hold = ref.qpos[ref.index(ref.tie_interval[0])]
            self.reach = reach_offsets(model, ik_data, hold, p.local, self.cfg.tool_index, self.cfg.reach_gravity)

    def next_patch(self) -> bool:
        """Move on after the current patch is tied; False when it was the last."""
        assert self.seq is not None
        self.before += self.seq.count
        if self.k + 1 >= len(self.patches):
            return False
        self.k += 1
        self.seq = None
        return True

    def shift_s(self) -> float:
        """Time of the side step from the previous patch's stance to the current one's [s]."""
        a, b = self.patches[self.k - 1].center_xy, self.patches[self.k].center_xy
        return math.hypot(b[0] - a[0], b[1] - a[1]) / self.speed_mps

    def reference_joints(self, ref: Reference, tau: float, dt: float) -> np.ndarray:
        """The reference joints at ``tau`` plus the reach to the current point (advances the reach one step)."""
        seq = self.seq
        joints = ref.joints(tau)
        if seq is None or self.reach is None:
            return joints
        reach_step(self.delta, self.reach[min(seq.index, seq.count - 1)], seq.all_done, tau,
                   float(ref.phase_times[PHASE_ORDER.index("lower")]), ref.tie_interval[0], dt,
                   self.cfg.retract_tau_s(seq.all_done))
        return joints + self.delta

    def closed_loop(self, joints: np.ndarray, model: mujoco.MjModel, data: mujoco.MjData, body: BodyIndex,
                    ref: Reference, tau: float, yaw: float, tying: bool, ranges: np.ndarray, dt: float) -> np.ndarray:
        """``joints`` plus the arms' closed-loop offset (as the skill env's tie mode): toward the current point's
        hand targets once the clock holds at the tie posture while ``tying``, decaying otherwise."""
        seq = self.seq
        if self.feedback is None or seq is None:
            return joints
        targets = feedback_targets(seq.current, tying and not seq.all_done, tau, ref.tie_interval[0], yaw,
                                   self.cfg.tool_index)
        sites = np.array([body.sites["hand_l"], body.sites["hand_r"]])
        return self.feedback.apply(model, data, sites, body.qvel_joints, targets, joints, ranges, dt,
                                   self.cfg.retract_tau_s(seq.all_done))

    def advance(self, hands: np.ndarray, half_size: tuple[float, float, float], yaw: float, dt: float) -> bool:
        """One control step of tying with the hands (2, 3) [m] after the step; True when a tie finished."""
        seq = self.seq
        assert seq is not None
        self.elapsed += dt
        self.working = not seq.all_done and tie_working(hands, seq.current, self.cfg, half_size, yaw)
        return seq.advance(self.working, dt, self.elapsed)

    def observation(self, data: mujoco.MjData, body: object, phase: float) -> np.ndarray:
        """The skill's observation for the current point (as the skill env's in tie mode)."""
        seq = self.seq
        assert seq is not None
        return observation(data, body, seq.current, seq.fraction, self.working, phase)  # type: ignore[arg-type]
