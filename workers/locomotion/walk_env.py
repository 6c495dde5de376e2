"""Gymnasium env for the learned walk: one worker follows a random course from a standing start.

Observation: ``[command (COMMAND_DIM), motion (MOTION_DIM)]`` — the command of
:mod:`workers.locomotion.command` and the shared motion features of :mod:`workers.observation` (the
discriminator sees the motion part only) — and, with ``observe_reference``, the reference joints (28) that
the next action's residual is added to: the policy then sees which planned step (length, turn, start, stop)
it corrects, which the phase and the reference speed alone do not say. Action: 28 PD targets, a residual on the phase-driven
procedural gait (``residual``, DReCon-like) or absolute targets normalised to the joint ranges
(``absolute``, AMP-like). Reward: the task terms of :mod:`workers.locomotion.reward` in
``info["reward_terms"]`` (the GAIL wrapper adds ``imitation``). Episodes end on a fall (terminated),
when the body has stood still at the goal for ``settle_s`` (truncated, success), when it strays
``lost_m`` from the path (terminated), or at the time limit (truncated).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import mujoco
import numpy as np

from workers.body import (
    FALL_ROOT_HEIGHT,
    JOINT_NAMES,
    NUM_JOINTS,
    BodyIndex,
    action_to_target,
    joint_ranges,
    load_model,
)
from workers.locomotion import command as cmd
from workers.locomotion import stepping
from workers.locomotion.assist import AssistConfig, AssistCurriculum, assist_wrench
from workers.locomotion.command import COMMAND_DIM, CommandConfig, CommandState
from workers.locomotion.course import Course, CourseConfig, random_course
from workers.locomotion.cycle import GaitCycle
from workers.locomotion.reward import WalkRewardConfig, walk_reward_terms
from workers.locomotion.rsi import StartStates
from workers.locomotion.stepping import StepFamily
from workers.observation import MOTION_DIM, motion_features

ActionMode = Literal["absolute", "residual"]
WALK_OBS_DIM = COMMAND_DIM + MOTION_DIM  # without the reference block (observe_reference: False)


def walk_obs_dim(cfg: WalkEnvConfig) -> int:
    """The observation's length for ``cfg``: command, motion and (``observe_reference``) the reference joints."""
    return WALK_OBS_DIM + (NUM_JOINTS if cfg.observe_reference else 0)


@dataclass(frozen=True)
class WalkEnvConfig:
    """Configuration of the walking env."""

    control_dt: float = 1.0 / 30.0  # policy step [s]
    substeps: int = 4  # physics steps per policy step (120 Hz)
    action_mode: ActionMode = "residual"  # residual on the procedural gait, or absolute PD targets
    residual_arms: float = 0.3  # shoulders, elbows, wrists [rad per unit action]
    residual_trunk: float = 0.2  # abdomen and neck [rad per unit action]
    residual_legs: float = 0.35  # hips and knees [rad per unit action]
    residual_ankles: float = 0.3  # ankles [rad per unit action]
    settle_s: float = 0.5  # standing still at the goal this long ends the episode as a success [s]
    still_mps: float = 0.25  # planar speed counted as standing still [m/s]
    lost_m: float = 2.0  # lateral deviation that ends the episode as lost [m]
    time_slack_s: float = 8.0  # time limit = path length / time_limit_speed + this [s]
    time_limit_speed: float = 0.6  # [m/s], see time_slack_s
    rsi_prob: float = 0.0  # probability of starting mid-walk from a clip state (needs start states)
    assist: AssistConfig = field(default_factory=AssistConfig)  # training-only root assistance (fades out)
    course: CourseConfig = field(default_factory=CourseConfig)
    command: CommandConfig = field(default_factory=CommandConfig)
    reward: WalkRewardConfig = field(default_factory=WalkRewardConfig)
    observe_reference: bool = False  # append the reference joints the residual is added to (28) to the observation

    @functools.cached_property
    def residual_scales(self) -> np.ndarray:
        """Per-joint residual scale [rad per unit action], (28,), JOINT_NAMES order, read-only."""
        def scale(name: str) -> float:
            if "ankle" in name:
                return self.residual_ankles
            if name.startswith(("hip", "knee")):
                return self.residual_legs
            if name.startswith(("abdomen", "neck")):
                return self.residual_trunk
            return self.residual_arms

        out = np.array([scale(n) for n in JOINT_NAMES])
        out.flags.writeable = False
        return out


def pd_targets(action: np.ndarray, reference: np.ndarray, cfg: WalkEnvConfig, ranges: np.ndarray) -> np.ndarray:
    """PD targets [rad] of an action (N, 28) or (28,) on reference joints of the same shape."""
    a = np.clip(action, -1.0, 1.0)
    if cfg.action_mode == "absolute":
        return action_to_target(a, ranges)
    return np.clip(reference + cfg.residual_scales * a, ranges[:, 0], ranges[:, 1])


class WalkEnv(gym.Env[np.ndarray, np.ndarray]):
    """One worker, one random course (or ``options['course']``), standing start."""

    metadata = {"render_modes": []}

    def __init__(self, config: WalkEnvConfig | None = None, cycle: GaitCycle | StepFamily | None = None,
                 starts: StartStates | None = None, curriculum: AssistCurriculum | None = None) -> None:
        self.cfg = config or WalkEnvConfig()
        adaptive = self.cfg.assist.schedule == "adaptive"
        # The adaptive assistance schedule is shared by a run's envs (the adapter passes one in).
        self.curriculum = curriculum if curriculum is not None or not adaptive else AssistCurriculum(self.cfg.assist)
        self._assisted = True
        self.cycle = cycle
        self._family = cycle if isinstance(cycle, StepFamily) else None  # reference planned_family
        # Control steps the yaw rates of the turn reward are averaged over: one planned step (the pelvis swings
        # with every step); 15 (0.5 s) without planned steps.
        self._rate_window = self._family.per_step if self._family is not None else 15
        self.starts = starts
        self.model = load_model()
        self.model.opt.timestep = self.cfg.control_dt / self.cfg.substeps
        self.data = mujoco.MjData(self.model)
        self.idx = BodyIndex.from_model(self.model)
        self._floor = self.model.geom("floor").id
        bad = [self.model.geom_bodyid[g] not in self.idx.ground_ok_bodies for g in range(self.model.ngeom)]
        bad[self._floor] = False
        self._bad_ground = bad
        self._ranges = joint_ranges()
        self.obs_dim = walk_obs_dim(self.cfg)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(self.obs_dim,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(NUM_JOINTS,), dtype=np.float32)
        self.course = Course(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.0)
        self.state = CommandState.start(self.course.points)
        self.t = 0.0
        self._still_s = 0.0
        self._t_limit = 0.0
        self.env_steps = 0  # control steps since construction (the assistance curriculum's clock)
        self._mass = float(self.model.body_subtreemass[self.idx.root_body])
        self._leader_s = 0.0

    # --- episode ---------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        course = options.get("course")
        self.course = course if isinstance(course, Course) else random_course(self.np_random, self.cfg.course)
        self.state = CommandState.start(self.course.points)
        if self.curriculum is not None:  # a share of episodes without any assistance (the real task)
            self._assisted = bool(self.np_random.random() >= self.cfg.assist.free_share)
        mujoco.mj_resetData(self.model, self.data)
        x, y = (float(v) for v in self.course.points[0])
        yaw = self.course.start_yaw
        self.data.qpos[:3] = (x, y, self.model.qpos0[2])
        self.data.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        self.data.ctrl[self.idx.ctrl] = np.clip(0.0, self._ranges[:, 0], self._ranges[:, 1])
        family = self._family
        if family is not None:  # the planned walk starts from its own standing pose
            self.data.qpos[2] = family.stand_qpos[2]
            self.data.qpos[7:] = family.stand_qpos[7:]
            self.data.ctrl[self.idx.ctrl] = np.clip(family.stand, self._ranges[:, 0], self._ranges[:, 1])
        has_starts = (self.starts is not None and len(self.starts) > 0) or (family is not None and len(family.rsi_phase) > 0)
        rsi = has_starts and bool(options.get("rsi", self.np_random.random() < self.cfg.rsi_prob))
        if rsi and family is not None:
            self._start_mid_family(family, x, y, yaw)
        elif rsi:
            self._start_mid_walk(x, y, yaw)
        mujoco.mj_forward(self.model, self.data)
        self._ref = cmd.reference_joints(self.state, self.cfg.command, self.cycle)
        self.t = 0.0
        self._yaws = [self.course.start_yaw]  # headings of the last control steps (yaw-rate averages)
        self._ref_turn: list[float] = []  # the reference's yaw rates over the same steps [rad/s]
        self._still_s = 0.0
        self._t_limit = self.course.length / self.cfg.time_limit_speed + self.cfg.time_slack_s
        self._leader_s = 0.0
        return self._obs(), {"course_length": self.course.length, "waypoints": len(self.course.points) - 1,
                             "rsi": rsi}

    def _start_mid_family(self, fam: StepFamily, x: float, y: float, yaw: float) -> None:
        """A mid-walk state of one of the planned cycles, turned to face ``yaw`` at (x, y); the step chooser
        continues that cycle from the state's phase and decides at the next step boundary."""
        i = int(self.np_random.integers(len(fam.rsi_phase)))
        self._place_state(fam.rsi_qpos[i], fam.rsi_qvel[i], x, y, yaw)
        self.state.stepper = stepping.mid_walk_state(fam, self.cfg.command.stepper, i)
        self.state.phase = fam.phase_at(self.state.stepper.k)
        self.state.v_ref = float(fam.rsi_step[i, 0]) / fam.step_s
        self.state.v_path = self.state.v_ref

    def _place_state(self, qpos: np.ndarray, qvel: np.ndarray, x: float, y: float, yaw: float) -> None:
        """Set the body to ``qpos``/``qvel`` turned about z to face ``yaw``, its root at (x, y)."""
        q, v = qpos.copy(), qvel.copy()
        turn = yaw - cmd.heading_of(q[3:7])
        c, s = math.cos(turn), math.sin(turn)
        rot = np.array([math.cos(turn / 2), 0.0, 0.0, math.sin(turn / 2)])
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, rot, q[3:7])
        q[:2] = (x, y)
        q[3:7] = quat
        v[:2] = (c * v[0] - s * v[1], s * v[0] + c * v[1])  # free-joint linear velocity is in world axes
        self.data.qpos[:] = q
        self.data.qvel[:] = v
        self.data.ctrl[self.idx.ctrl] = np.clip(q[7:], self._ranges[:, 0], self._ranges[:, 1])

    def _start_mid_walk(self, x: float, y: float, yaw: float) -> None:
        """Pose and velocity of a random clip state, turned to face ``yaw`` at (x, y); the reference
        continues from that state's phase and speed."""
        assert self.starts is not None
        k = int(self.np_random.integers(len(self.starts)))
        self._place_state(self.starts.qpos[k], self.starts.qvel[k], x, y, yaw)
        self.state.phase = float(self.starts.phase[k])
        self.state.v_ref = min(float(self.starts.speed[k]), self.cfg.command.speed_mps)
        self.state.v_path = self.state.v_ref

    def root_xy_yaw(self) -> tuple[np.ndarray, float]:
        """Planar root position [m] and heading [rad]."""
        q = self.data.qpos
        return np.array([q[0], q[1]]), cmd.heading_of(q[3:7])

    def reference(self) -> np.ndarray:
        """The kinematic reference joints for the current command state (28,) [rad]."""
        return cmd.reference_joints(self.state, self.cfg.command, self.cycle)

    # --- stepping --------------------------------------------------------------------------------
    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        c = self.cfg
        self.data.ctrl[self.idx.ctrl] = pd_targets(np.asarray(action, np.float64), self._ref, c, self._ranges)
        assist_frac = self._apply_assist()
        mujoco.mj_step(self.model, self.data, nstep=c.substeps)
        self.data.xfrc_applied[self.idx.root_body] = 0.0
        self.env_steps += 1
        self.t += c.control_dt
        qpos, qvel = self.data.qpos, self.data.qvel
        unstable = not math.isfinite(float(qpos @ qpos)) or float(np.abs(qvel).max()) > 200.0
        xy, yaw = self.root_xy_yaw() if not unstable else (np.zeros(2), 0.0)
        st = self.state
        cmd.advance(st, xy, yaw, c.control_dt, c.command, self._family)
        self._ref = cmd.reference_joints(st, c.command, self.cycle)  # this step's end = the next step's start
        pose_rms = 0.0
        if c.reward.w_pose > 0.0 and not unstable:
            dq = qpos[self.idx.qpos_joints] - self._ref
            pose_rms = math.sqrt(float(dq @ dq) / NUM_JOINTS)
        v_xy = np.array([qvel[0], qvel[1]]) if not unstable else np.zeros(2)
        to_carrot = cmd.carrot(st, c.command) - xy
        n = float(np.hypot(*to_carrot))
        v_target = st.v_path if c.reward.speed_target == "path" else st.v_ref
        v_des = v_target * to_carrot / n if n > 1e-6 else np.zeros(2)
        heading_err = _wrap(cmd.path_heading(st, st.s) - yaw)
        goal_dist = float(np.hypot(*(st.goal - xy)))
        speed = float(np.hypot(*v_xy))
        near_end = st.s > st.length - c.reward.goal_m - 0.3  # not a loop's early pass near the goal
        zz = float(self.data.xmat[self.idx.root_body][8]) if not unstable else 1.0  # pelvis z axis · world z
        tilt = math.acos(min(1.0, max(-1.0, zz)))
        yaw_rate_err = 0.0
        if c.reward.w_turn > 0.0 or c.reward.composition == "gated_turn":
            # Yaw rates averaged over the last step's worth of control steps: the pelvis swings with every step.
            self._yaws.append(yaw if not unstable else self._yaws[-1])
            self._ref_turn.append(self._ref_rate(st))
            del self._yaws[:-self._rate_window - 1], self._ref_turn[:-self._rate_window]
            span = (len(self._yaws) - 1) * c.control_dt
            rate = _wrap(self._yaws[-1] - self._yaws[0]) / span if span > 0 else 0.0
            yaw_rate_err = rate - float(np.mean(self._ref_turn))
        terms = walk_reward_terms(float(np.hypot(*(v_xy - v_des))), heading_err, st.lateral,
                                  goal_dist if near_end else math.inf, speed, tilt, c.reward, pose_rms, yaw_rate_err)
        if c.assist.active:
            terms["assist"] = -c.reward.w_task * c.assist.w_penalty * assist_frac
        reward = float(sum(terms.values()))
        fallen = unstable or self._has_fallen()
        at_goal = near_end and goal_dist < c.reward.goal_m
        self._still_s = self._still_s + c.control_dt if (at_goal and speed < c.still_mps) else 0.0
        settled = self._still_s >= c.settle_s - 1e-9
        lost = st.lateral > c.lost_m
        terminated = fallen or lost
        truncated = (not terminated) and (settled or self.t >= self._t_limit - 1e-9)
        info: dict[str, Any] = {"reward_terms": terms, "fallen": fallen, "lost": lost, "goal_dist": goal_dist,
                                "lateral": st.lateral, "speed": speed, "t": self.t, "s": st.s,
                                "assist_frac_bw": assist_frac}
        if terminated or truncated:
            info["is_success"] = bool(at_goal and not fallen)
            info["progress"] = st.s / max(self.course.length, 1e-9)
            if self.curriculum is not None:
                info["assisted"] = self._assisted
                info["assist_strength"] = self.curriculum.strength
                if self._assisted:
                    self.curriculum.episode_end(terminated)
        obs = self._obs() if not unstable else np.zeros(self.obs_dim, dtype=np.float32)
        return obs, reward, terminated, truncated, info

    def _ref_rate(self, st: CommandState) -> float:
        """The reference's planned yaw rate this control step [rad/s] (0 without planned steps)."""
        if self._family is not None and st.stepper is not None and not st.stepper.stopped:
            return stepping.step_params(st.stepper, self._family)[1] / self._family.step_s
        return 0.0

    def _apply_assist(self) -> float:
        """Set the assistance wrench on the pelvis for this control step; returns |force| / body weight."""
        a = self.cfg.assist
        torque_scale = 1.0
        if self.curriculum is not None:
            strength, torque = self.curriculum.split() if self._assisted else (0.0, 0.0)
            torque_scale = torque / strength if strength > 0.0 else 0.0
        else:
            strength = a.strength(self.env_steps)
        if strength <= 0.0:
            return 0.0
        st, dt = self.state, self.cfg.control_dt
        xy, yaw = self.root_xy_yaw()
        self._leader_s = min(max(self._leader_s + st.v_ref * dt, st.s - a.lead_m), st.s + a.lead_m, st.length)
        lead = cmd.point_at(st.points, st.s_vertex, self._leader_s)
        ahead = cmd.point_at(st.points, st.s_vertex, self._leader_s + 0.05) - lead
        n = float(np.hypot(*ahead))
        lead_v = st.v_ref * ahead / n if n > 1e-9 else np.zeros(2)
        rb = self.idx.root_body
        w_world = self.data.xmat[rb].reshape(3, 3) @ self.data.qvel[3:6]  # free-joint angular velocity is local
        wrench, frac = assist_wrench(a, strength, self._mass, xy, self.data.qvel[:2], lead, lead_v,
                                     self.data.xmat[rb], w_world, _wrap(cmd.path_heading(st, st.s) - yaw),
                                     torque_scale)
        self.data.xfrc_applied[rb] = wrench
        return frac

    def _has_fallen(self) -> bool:
        if self.data.xpos[self.idx.root_body][2] < max(FALL_ROOT_HEIGHT, 0.6):
            return True
        n = self.data.ncon
        floor, bad = self._floor, self._bad_ground
        for g0, g1 in self.data.contact.geom[:n].tolist():
            if (g0 == floor and bad[g1]) or (g1 == floor and bad[g0]):
                return True
        return False

    def _obs(self) -> np.ndarray:
        xy, yaw = self.root_xy_yaw()
        out = np.empty(self.obs_dim, dtype=np.float32)
        out[:COMMAND_DIM] = cmd.features(self.state, xy, yaw, self.cfg.command)
        out[COMMAND_DIM:WALK_OBS_DIM] = motion_features(self.data, self.idx)
        if self.cfg.observe_reference:
            out[WALK_OBS_DIM:] = self._ref
        return out


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
