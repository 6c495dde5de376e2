"""The learned tying skill inside the site world: placement, reference clock, batched policy, posture.

One code path for the physics executor and for physics calibration (``site-abs calibrate``), so the
calibration measures exactly what the executor does. It reproduces the skill env's conditions
(:class:`workers.skill_env.SkillEnv`) in the world: the worker starts in the reference pose of the
skill's ``start_phase`` (reference time ``t_start``), transformed so the reference tie point lies on
the area's tie point, facing it (plus the skill env's start noise); PD targets are
:func:`workers.skill_env.residual_to_target` of the action on the reference joints at the reference
time ``tau``; the observation's phase is ``tau / duration`` (``SiteWorld.assign`` with a phase offset).

Beyond the skill env: an area may need longer than the reference's tie phase, so while unfinished the
reference loops inside the tie phase between two nearly equal poses (:func:`loop_points`); when the
area finishes during the tie phase the reference jumps to the tie end and the worker rises. Phases
are measured from the physics state: ``lower`` until both hands are first in the area, ``tie`` until
the area is finished, ``rise`` until the reference's rise is over and the root is upright again.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from site_abs.ergonomics import (
    EXPOSURE_FIELDS,
    PostureFrame,
    PostureSampler,
    frame_exposure,
    score_angles,
)
from site_abs.executors.physics.tie_patches import PatchWork, TieArea, plan_patches
from workers.body import JOINT_NAMES, NUM_JOINTS, joint_ranges, load_model, target_to_action
from workers.motion import PHASE_ORDER, Reference
from workers.skill_env import residual_to_target
from workers.skills import Skill
from workers.tie_points import area_spacing
from workers.world import SiteWorld, yaw_quat

_KNEES = (JOINT_NAMES.index("knee_l"), JOINT_NAMES.index("knee_r"))
#: Tie phases of a job (``recover``: fallen, held until it is reset; ``shift``: tie by tie, stepping to the
#: next patch of the area, held kinematically).
STATES = ("lower", "tie", "rise", "recover", "shift", "done")
#: Sim time between ergonomic posture samples of a tying worker [s] (~5 Hz; a sample is a copy of its rows).
#: Every control step in between counts the latest sample, so the averages stay step-weighted; the samples
#: of an accumulator are scored together when its statistics are read (one ~2 ms scoring, not one per sample).
ERGO_SAMPLE_S = 0.2
_N_ERGO = len(EXPOSURE_FIELDS)


@functools.cache
def ik_model() -> mujoco.MjModel:
    """One worker alone (the skill env's model), loaded once: the reach IK works in the reference's frame, not the
    world, and a placement's velocity is a pose difference on it."""
    return load_model()


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def start_time(skill: Skill, ref: Reference) -> float:
    """Reference time [s] of the skill's start phase (as ``SkillEnv.start_time``)."""
    return float(ref.phase_times[PHASE_ORDER.index(skill.env_config.start_phase)])


def placed_qpos(ref: Reference, tau: float, tie_xy: tuple[float, float], yaw: float) -> np.ndarray:
    """Reference pose at ``tau`` in the site frame: reference tie point on ``tie_xy`` [m], heading ``yaw`` [rad]."""
    q = ref.qpos[ref.index(tau)].copy()
    c, s = math.cos(yaw), math.sin(yaw)
    rel = q[:2] - ref.tie_point[:2]
    q[0] = tie_xy[0] + c * rel[0] - s * rel[1]
    q[1] = tie_xy[1] + s * rel[0] + c * rel[1]
    q[3:7] = quat_mul(np.asarray(yaw_quat(yaw)), q[3:7])
    return q


def loop_points(ref: Reference, min_span_s: float = 1.0) -> tuple[float, float]:
    """Reference times (a, b) inside the tie phase with the closest joint poses, b - a >= ``min_span_s``.

    While an area is unfinished the reference jumps from b back to a (a seamless loop of the tying motion).
    """
    t0, t1 = ref.tie_interval
    i0, i1 = ref.index(t0), ref.index(t1)
    third = max(1, (i1 - i0) // 3)
    q = ref.qpos[:, 7:]
    best = (math.inf, i0, i1)
    for a in range(i0, i0 + third + 1):
        for b in range(max(a + 1, i1 - third), i1 + 1):
            if (b - a) * ref.dt < min_span_s - 1e-9:
                continue
            d = float(np.linalg.norm(q[a] - q[b]))
            if d < best[0] - 1e-9:
                best = (d, a, b)
    return best[1] * ref.dt, best[2] * ref.dt


def posture(world: SiteWorld, i: int) -> tuple[float, float]:
    """Trunk flexion from vertical (chest above pelvis) [deg] and mean knee flexion [deg] of worker ``i``."""
    b = world.bodies[i]
    v = world.data.site_xpos[b.sites["chest"]] - world.data.site_xpos[b.sites["root"]]
    trunk = math.degrees(math.atan2(math.hypot(v[0], v[1]), v[2]))
    q = world.data.qpos[b.qpos_joints[list(_KNEES)]]
    return trunk, math.degrees(0.5 * (float(q[0]) + float(q[1])))


@dataclass
class PostureAcc:
    """Running posture sums over control steps; ergonomic posture samples with the steps each was held."""

    steps: int = 0
    gt20: int = 0
    gt60: int = 0
    knee: float = 0.0
    samples: list[PostureFrame] = field(default_factory=list)  # ergonomic posture samples, in order
    held: list[int] = field(default_factory=list)  # control steps each sample stands for
    sampler: PostureSampler | None = None  # the worker's sampler that took them (turns them into angles)

    def add(self, trunk_deg: float, knee_deg: float, sample: PostureFrame | None = None,
            sampler: PostureSampler | None = None) -> None:
        self.steps += 1
        self.gt20 += trunk_deg > 20.0
        self.gt60 += trunk_deg > 60.0
        self.knee += knee_deg
        if sample is not None:
            if self.sampler is None:
                self.sampler = sampler
            if self.samples and self.samples[-1] is sample:
                self.held[-1] += 1
            else:
                self.samples.append(sample)
                self.held.append(1)

    def shares(self) -> tuple[float, float, float]:
        """(share > 20°, share > 60°, mean knee flexion [deg]); zeros when empty."""
        if not self.steps:
            return 0.0, 0.0, 0.0
        return self.gt20 / self.steps, self.gt60 / self.steps, self.knee / self.steps

    def ergonomics(self) -> tuple[float, ...]:
        """Step-weighted means of the ergonomic exposure values (``EXPOSURE_FIELDS`` order) of the samples,
        scored in one call; NaN when there are none."""
        if not self.samples:
            return (math.nan,) * _N_ERGO
        if self.sampler is None:
            raise ValueError("PostureAcc has posture samples but no sampler: pass it to add() with the first one")
        values = frame_exposure(score_angles(self.sampler.angles(self.samples), 1.0 / ERGO_SAMPLE_S))
        w = np.asarray(self.held, dtype=np.float64)
        return tuple(float(v) for v in (w @ values) / w.sum())

    def stats(self) -> tuple[float, ...]:
        """:meth:`shares` then :meth:`ergonomics`: the statistics of a posture record, in its field order."""
        return (*self.shares(), *self.ergonomics())


@dataclass
class TieJob:
    """One worker tying one area of the world with a learned skill."""

    agent: str  # world agent name ("w0", ...)
    index: int  # worker index in the world
    skill: Skill  # the learned skill
    ref: Reference  # reference at the area's height
    area_index: int  # world area index
    tie_xy: tuple[float, float]  # tie point in the plan [m]
    yaw: float  # heading of the worker facing the tie point [rad]
    work_s: float  # hands-in-area time the area needs [s]
    t_start: float  # reference start time [s]
    loop: tuple[float, float]  # loop points inside the tie phase [s]
    rise_end: float  # reference time at which the rise is over [s]
    tau: float = 0.0  # current reference time [s]
    state: str = "lower"  # one of STATES
    progress: float = 0.0  # area progress 0-1 (mirrors the world)
    phase_s: dict[str, float] = field(default_factory=lambda: {"lower": 0.0, "tie": 0.0, "rise": 0.0})
    phase_posture: dict[str, PostureAcc] = field(default_factory=lambda: {p: PostureAcc() for p in ("lower", "tie", "rise")})
    segment: PostureAcc = field(default_factory=PostureAcc)  # posture since the segment started
    recover_left_s: float = 0.0  # time left in the recovery hold [s]
    falls: int = 0  # falls during this job
    stall_s: float = 0.0  # time in the tie state without progress (hands out of the area) [s]
    ergo: PostureFrame | None = None  # latest ergonomic posture sample (None: none yet)
    ergo_age_s: float = math.inf  # sim time since it was taken [s]
    points: PatchWork | None = None  # tie by tie: the area's patches of tie points (None: one-point area)
    shift_left_s: float = 0.0  # tie by tie: time left in the side step to the next patch [s]
    _ik: mujoco.MjData | None = field(default=None, repr=False)  # scratch data of the reach IK
    _sampler: PostureSampler | None = field(default=None, repr=False)  # this worker's posture sampler

    @staticmethod
    def make(agent: str, index: int, skill: Skill, area_index: int, tie_xyz: tuple[float, float, float],
             yaw: float, work_s: float, tie_area: TieArea | None = None, shift_mps: float = 1.0) -> TieJob:
        """A job at ``tie_xyz``; ``tie_area`` (for a tie-by-tie skill) makes it tie the area point by point."""
        ref = skill.library.reference(round(float(tie_xyz[2]), 3), skill.env_config.control_dt)
        t_start = start_time(skill, ref)
        rise_end = float(ref.phase_times[PHASE_ORDER.index("rise") + 1])
        job = TieJob(agent, index, skill, ref, area_index, (float(tie_xyz[0]), float(tie_xyz[1])), float(yaw),
                     float(work_s), t_start, loop_points(ref), rise_end, tau=t_start)
        cfg = skill.env_config.ties
        if tie_area is not None and cfg is not None:
            vertical = float(tie_xyz[2]) >= cfg.vertical_from_m
            spacing = area_spacing(tie_area.footprint, tie_area.ties, vertical, cfg.spacing_m)
            patches = plan_patches(ref, job.tie_xy, job.yaw, tie_area.ties, spacing, vertical, cfg)
            job.points = PatchWork(cfg, patches, tie_area.cycle_s, tie_area.ties, shift_mps)
            job.tie_xy = patches[0].center_xy
        return job

    def place(self, world: SiteWorld, rng: np.random.Generator | None) -> None:
        """Put the worker in the start pose (with the skill env's start noise from ``rng``) and start the clock."""
        cfg = self.skill.env_config
        yaw, (x, y) = self.yaw, self.tie_xy
        if rng is not None:  # the skill env rotates the reference frame about the start and shifts it
            yaw += float(rng.uniform(-cfg.start_yaw_noise, cfg.start_yaw_noise))
            dx, dy = rng.uniform(-cfg.start_noise_m, cfg.start_noise_m, size=2)
            x, y = x + float(dx), y + float(dy)
        self.tau = self.t_start
        q0 = placed_qpos(self.ref, self.tau, (x, y), yaw)
        # Moving with the reference's velocity at tau, as the skill env starts its episodes. Placed at rest, the
        # body fell far more often: rebar_tie_points trained with start_noise body, at 0.05 m, with the site's
        # patch, in the skill env: 32 of 32 with the reference's velocity, 17 of 32 at rest (session 12, NOTES).
        i0 = self.ref.index(self.tau)
        qvel = None
        if i0 + 1 < self.ref.qpos.shape[0]:
            q1 = placed_qpos(self.ref, (i0 + 1) * self.ref.dt, (x, y), yaw)
            qvel = np.zeros(6 + NUM_JOINTS)
            mujoco.mj_differentiatePos(ik_model(), qvel, self.ref.dt, q0, q1)
        world.set_pose(self.agent, q0, qvel)
        pw = self.points
        if pw is not None:  # a new patch starts its ties; after a fall the patch's ties so far are kept
            if pw.seq is None:
                model = ik_model()
                if self._ik is None:
                    self._ik = mujoco.MjData(model)
                pw.start_patch(model, self._ik, self.ref, self.tau)
            pw.delta[:] = 0.0
            if pw.feedback is not None:
                pw.feedback.reset()
        self.rephase(world)

    def reseat(self, world: SiteWorld) -> None:
        """Put the worker back into the reference's tie pose (hands on the tie point), at rest."""
        self.tau = self.loop[0] if self.points is None else self.ref.tie_interval[0]
        self.stall_s = 0.0
        if self.points is not None and self.points.feedback is not None:
            self.points.feedback.reset()  # the closed loop starts again from the reseated pose
        world.set_pose(self.agent, placed_qpos(self.ref, self.tau, self.tie_xy, self.yaw))
        self.rephase(world)

    def rephase(self, world: SiteWorld) -> None:
        world.assign(self.agent, self.area_index, self.ref.duration, phase_offset_s=self.tau)
        if self.points is not None and self.points.seq is not None:
            world.set_target(self.agent, self.points.seq.current)

    def targets_action(self, action: np.ndarray, ranges: np.ndarray, world: SiteWorld) -> np.ndarray:
        """World action (normalised absolute PD target) for the policy's residual ``action``."""
        cfg = self.skill.env_config
        if cfg.action_mode == "absolute":
            return action
        pw = self.points
        if pw is None:
            joints = self.ref.joints(self.tau)
        else:
            joints = pw.closed_loop(pw.reference_joints(self.ref, self.tau, cfg.control_dt), world.model, world.data,
                                    world.bodies[self.index], self.ref, self.tau, self.yaw,
                                    self.state in ("lower", "tie"), ranges, cfg.control_dt)
        target = residual_to_target(action, joints, cfg.residual_scales, ranges)
        return np.clip(target_to_action(target, ranges), -1.0, 1.0)

    def after_step(self, world: SiteWorld, dt: float, in_area: bool, progress: float) -> bool:
        """Advance the reference clock and the phase after a world step; True if the reference was re-timed."""
        self._record_posture(world, dt)
        if self.points is not None:
            return self._after_step_points(world, dt)
        self.stall_s = self.stall_s + dt if self.state == "tie" and progress <= self.progress else 0.0
        self.progress = progress
        self.tau += dt
        retimed = False
        if self.state == "lower" and in_area:
            self.state = "tie"
        if self.state in ("lower", "tie") and progress >= 1.0:
            self.state = "rise"
            tie_end = self.ref.tie_interval[1]
            if self.tau < tie_end:
                self.tau, retimed = tie_end, True
        elif self.state in ("lower", "tie") and self.tau >= self.loop[1]:
            self.tau, retimed = self.loop[0], True
        if self.state == "rise" and self.tau >= self.rise_end and self._upright(world):
            self.state = "done"
        if retimed:
            self.rephase(world)
        return retimed

    def _record_posture(self, world: SiteWorld, dt: float) -> None:
        trunk, knee = posture(world, self.index)
        if self._sampler is None:
            self._sampler = PostureSampler(world.model, world.bodies[self.index])
        if self.ergo_age_s >= ERGO_SAMPLE_S - 1e-9:
            self.ergo = self._sampler.frame(world.data)
            self.ergo_age_s = 0.0
        self.ergo_age_s += dt
        if self.state in self.phase_s:
            self.phase_s[self.state] += dt
            self.phase_posture[self.state].add(trunk, knee, self.ergo, self._sampler)
        self.segment.add(trunk, knee, self.ergo, self._sampler)

    def _upright(self, world: SiteWorld) -> bool:
        root_z = float(world.data.xpos[world.bodies[self.index].root_body][2])
        return root_z > self.skill.env_config.upright_height

    def _after_step_points(self, world: SiteWorld, dt: float) -> bool:
        """Tie by tie: the tie rule on the current point, the held reference clock, patch after patch.

        As the skill env's tie mode: the clock holds at the start of the tie phase while the patch has ties
        left and jumps to its end when the last is done; the area's progress counts finished ties. After the
        rise the job goes to ``shift`` (the executor holds the worker for the side step and places it at
        the next patch) or, after the last patch, ``done``.
        """
        pw, ref = self.points, self.ref
        assert pw is not None and pw.seq is not None
        body = world.bodies[self.index]
        seq = pw.seq
        finished_tie = False
        if self.state in ("lower", "tie"):
            hands = world.data.site_xpos[[body.sites["hand_l"], body.sites["hand_r"]]]
            finished_tie = pw.advance(hands, self.skill.env_config.area_half_size, self.yaw, dt)
        progress = pw.fraction
        world.set_area_progress(self.area_index, progress)
        tie0, tie1 = ref.tie_interval
        # Stalled: no progress in the tie state, or in the tie posture (the clock held) without reaching the point.
        holding = self.state == "tie" or (self.state == "lower" and self.tau >= tie0 - 1e-9)
        self.stall_s = self.stall_s + dt if holding and progress <= self.progress else 0.0
        self.progress = progress
        if self.state in ("lower", "tie") and not seq.all_done:  # hold the tie posture (the skill env's clock)
            self.tau = min(self.tau + dt, tie0) if self.tau < tie0 else self.tau
        else:
            self.tau += dt
        retimed = False
        if finished_tie and not seq.all_done:
            world.set_target(self.agent, seq.current)
        if self.state == "lower" and pw.working:
            self.state = "tie"
        if self.state in ("lower", "tie") and seq.all_done:
            self.state = "rise"
            if self.tau < tie1:
                self.tau, retimed = tie1, True
        if self.state == "rise" and self.tau >= self.rise_end and self._upright(world):
            if pw.next_patch():
                self.state, self.shift_left_s = "shift", pw.shift_s()
            else:
                self.state = "done"
        if retimed:
            self.rephase(world)
        return retimed

    def next_stance(self) -> tuple[float, float]:
        """Tie by tie, in ``shift``: where the worker stands for the next patch (its tie point) [m]."""
        assert self.points is not None
        self.tie_xy = self.points.patch.center_xy
        return self.tie_xy


def batched_actions(jobs: list[TieJob], obs: np.ndarray, world: SiteWorld) -> dict[str, np.ndarray]:
    """World actions of all tying ``jobs``: one ``skill.act`` call per skill for all its workers.

    ``obs`` is the world's observation array (N, OBS_DIM) indexed by worker index.
    """
    ranges = joint_ranges()
    out: dict[str, np.ndarray] = {}
    by_skill: dict[int, list[TieJob]] = {}
    for job in jobs:
        by_skill.setdefault(id(job.skill), []).append(job)
    for group in by_skill.values():
        acts = group[0].skill.act(obs[[j.index for j in group]])
        for job, a in zip(group, acts, strict=True):
            out[job.agent] = job.targets_action(a.astype(np.float64), ranges, world)
    return out


def tie_obs(world: SiteWorld, jobs: list[TieJob], into: np.ndarray) -> None:
    """Tie by tie: the rows of ``into`` (N, OBS_DIM) of ``jobs`` working points name their current tie point, the
    patch's progress and the tie rule (the skill env's tie mode), not the world's area centre, progress and
    hands-in-area."""
    for job in jobs:
        pw = job.points
        if pw is not None and pw.seq is not None and job.state in ("lower", "tie", "rise"):
            into[job.index] = pw.observation(world.data, world.bodies[job.index], job.tau / job.ref.duration)


def obs_array(world: SiteWorld, obs: dict[str, np.ndarray], into: np.ndarray) -> np.ndarray:
    """Copy the world's per-agent observation dict into the (N, OBS_DIM) array ``into``."""
    for name, o in obs.items():
        into[int(name[1:])] = o
    return into


def set_contacts(world: SiteWorld, index: int, on: bool, saved: dict[int, tuple[np.ndarray, np.ndarray]]) -> None:
    """Switch worker ``index``'s contacts off (kinematically driven: walking, held) or back on.

    ``saved`` keeps each worker's original (contype, conaffinity) between the calls.
    """
    geoms = world.bodies[index].geom_ids
    if index not in saved:
        saved[index] = (world.model.geom_contype[geoms].copy(), world.model.geom_conaffinity[geoms].copy())
    if on:
        world.model.geom_contype[geoms], world.model.geom_conaffinity[geoms] = saved[index]
    else:
        world.model.geom_contype[geoms] = 0
        world.model.geom_conaffinity[geoms] = 0


def zero_action() -> np.ndarray:
    return np.zeros(NUM_JOINTS)
