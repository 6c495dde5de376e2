"""Gymnasium env for training one skill on one worker and one work area (rebar tying at a height).

Observations: :func:`workers.observation.observation` (task + motion features, Table 1 of the
rebar-tying paper). Actions: 28 PD targets, either absolute (normalised to the joint ranges, as in the
world) or a residual on the kinematic reference for the episode's work height (DReCon-style).
Reward: ω^T·R^T (Eq. 1-5), every term named in ``info["reward_terms"]``; the imitation part ω^I·R^I is
added by the GAIL reward wrapper, which updates the same dict.

A step runs in the native kernel (:class:`workers.kernel.SkillStep`: PD targets before ``mj_step``; work
area, progress, reward terms, falls and the observation after it): a few microseconds of GIL-held work
around ``mj_step``, which releases the GIL, so envs stepped on several threads overlap.
:meth:`SkillEnv.step_python` is the reference it reproduces bit for bit.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np

from workers import kernel
from workers.body import (
    FALL_ROOT_HEIGHT,
    JOINT_NAMES,
    NUM_JOINTS,
    BodyIndex,
    action_to_target,
    joint_ranges,
    load_model,
)
from workers.height_sampling import AdaptiveHeights, HeightSamplingConfig
from workers.motion import PHASE_ORDER, Reference, ReferenceLibrary
from workers.observation import OBS_DIM, observation, single_batch
from workers.tasks import TaskRewardConfig, WorkArea, advance_progress, hands_in_area, task_reward_terms
from workers.tie_points import (
    ReachFeedback,
    TiePointsConfig,
    TieSequence,
    feedback_targets,
    layout,
    reach_offsets,
    reach_step,
    tie_reward_terms,
    tie_working,
)

ActionMode = Literal["absolute", "residual"]
_UNSTABLE_QVEL = 200.0  # a joint speed above this counts as numerically unstable, i.e. fallen [rad/s]


@dataclass(frozen=True)
class SkillEnvConfig:
    """Configuration of the single-worker skill env."""

    height_range: tuple[float, float] = (0.05, 1.6)  # work heights sampled uniformly per episode [m]
    work_s: float = 3.0  # time with both hands in the area needed to finish the task [s]
    area_half_size: tuple[float, float, float] = (0.12, 0.12, 0.10)  # work-area half extents [m]
    control_dt: float = 1.0 / 30.0  # policy step [s]
    substeps: int = 4  # physics steps per policy step (physics at 120 Hz)
    action_mode: ActionMode = "residual"  # absolute PD targets, or residual on the kinematic reference
    residual_scale: float = 0.4  # arms: residual action 1.0 = this many radians added to the reference
    residual_scale_trunk: float = 0.15  # abdomen and neck [rad per unit action]
    residual_scale_legs: float = 0.1  # hips and knees [rad per unit action]
    residual_scale_ankles: float = 0.05  # ankles (stiff; noise there topples the worker) [rad per unit action]
    start_phase: str = "stand"  # reference phase at which a default (non-RSI) episode starts
    rsi_prob: float = 0.5  # probability of reference-state initialisation (else the default start)
    rsi_max_phase: float = 0.8  # RSI samples start times in [0, rsi_max_phase · duration]
    end_slack_s: float = 1.5  # episode continues this long after the reference ends [s]
    start_noise_m: float = 0.02  # uniform noise on the start position [m]
    start_yaw_noise: float = 0.05  # uniform noise on the start heading [rad]
    # "rigid": the noise moves the body and the work area together (the relative geometry never changes);
    # "body": it moves the body only, the area and its tie points stay, as the physics executor places a worker
    # (site_abs/executors/physics/tying.py TieJob.place). Session 11: a model trained "rigid" fell at 0.30 m in
    # 5 of 16 site-world rollouts and in 0 of 16 with the placement noise off (models/rebar_tie_points/NOTES.md).
    start_noise: Literal["rigid", "body"] = "rigid"
    upright_height: float = 0.8  # root height counted as upright at the end of an episode [m]
    reward: TaskRewardConfig = field(default_factory=TaskRewardConfig)
    ties: TiePointsConfig | None = None  # tie by tie (workers/tie_points.py); None = one tie point per area
    height_sampling: HeightSamplingConfig = field(default_factory=HeightSamplingConfig)  # uniform or adaptive

    @functools.cached_property
    def residual_scales(self) -> np.ndarray:
        """Per-joint residual scale [rad per unit action], shape (28,), JOINT_NAMES order (read-only; built
        once per config, the physics executor asks for it every control step)."""
        def scale(name: str) -> float:
            if "ankle" in name:
                return self.residual_scale_ankles
            if name.startswith(("hip", "knee")):
                return self.residual_scale_legs
            if name.startswith(("abdomen", "neck")):
                return self.residual_scale_trunk
            return self.residual_scale

        out = np.array([scale(n) for n in JOINT_NAMES])
        out.flags.writeable = False
        return out


class BatchHandle(NamedTuple):
    """One env as ``workers._kernel.step_batch`` steps it: its kernel and the MuJoCo structs it views."""

    native: kernel.SkillStep
    model_address: int  # mjModel*
    data_address: int  # mjData* (the kernel checks that its arrays view this data)
    substeps: int  # mj_step calls per control step


class SkillEnv(gym.Env[np.ndarray, np.ndarray]):
    """One worker, one work area at a height; finish the tie and stand up again."""

    metadata = {"render_modes": []}

    def __init__(self, library: ReferenceLibrary, config: SkillEnvConfig | None = None,
                 heights: AdaptiveHeights | None = None) -> None:
        self.cfg = config or SkillEnvConfig()
        # Adaptive height sampling: one sampler shared by a run's envs (the training adapter passes it in).
        if heights is None and self.cfg.height_sampling.mode == "adaptive":
            heights = AdaptiveHeights(*self.cfg.height_range, self.cfg.height_sampling)
        self.heights = heights
        self.height = 0.0
        self._frame_yaw, self._frame_shift = 0.0, np.zeros(2)
        self._task_yaw, self._task_shift = 0.0, np.zeros(2)
        self.library = library
        self.model = load_model()
        self.model.opt.timestep = self.cfg.control_dt / self.cfg.substeps
        self.data = mujoco.MjData(self.model)
        self.idx = BodyIndex.from_model(self.model)
        self._floor = self.model.geom("floor").id
        ok = np.array([self.model.geom_bodyid[g] in self.idx.ground_ok_bodies for g in range(self.model.ngeom)])
        self._bad_ground_geom = ~ok
        self._bad_ground_geom[self._floor] = False
        self._bad_ground: list[bool] = self._bad_ground_geom.tolist()  # the same, for the per-step loop
        self._ranges = joint_ranges()
        self._residual_scales = self.cfg.residual_scales
        self._hand_sites = np.array([self.idx.sites["hand_l"], self.idx.sites["hand_r"]])
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(NUM_JOINTS,), dtype=np.float32)
        self._ref_cache: dict[float, Reference] = {}
        self.reference: Reference | None = None
        self.area = WorkArea(center=(0.0, 0.0, 0.0))
        # t [s], progress [0-1], in_area {0, 1}, fallen {0, 1}: read and written by the native step too
        self._state = np.zeros(4)
        self.t_start = 0.0
        self.ties: TieSequence | None = None  # tie mode: this episode's tie points and their state
        self._elapsed = 0.0  # tie mode: episode time since the reset [s] (the reference clock holds)
        self._budget_s = 0.0  # tie mode: episode time limit [s]
        self._reach: np.ndarray | None = None  # tie mode: IK reach offsets (K, 28) of the points [rad]
        self._reach_delta = np.zeros(NUM_JOINTS)  # tie mode: reach offset added to the reference now [rad]
        tcfg = self.cfg.ties
        self._feedback = ReachFeedback.from_config(tcfg) if tcfg is not None else None  # tie mode: closed-loop reach
        self._ik_data: mujoco.MjData | None = None  # tie mode: scratch data of the reach IK
        self._native = self._make_native()

    # --- episode state (views of ``_state``) -----------------------------------------------------
    @property
    def t(self) -> float:
        """Episode time on the reference's clock [s]."""
        return float(self._state[0])

    @t.setter
    def t(self, value: float) -> None:
        self._state[0] = value

    @property
    def progress(self) -> float:
        """Progress of the tie [0-1]."""
        return float(self._state[1])

    @progress.setter
    def progress(self, value: float) -> None:
        self._state[1] = value

    @property
    def in_area(self) -> bool:
        """Both hands in the work area after the last step or reset."""
        return bool(self._state[2])

    @in_area.setter
    def in_area(self, value: bool) -> None:
        self._state[2] = float(value)

    @property
    def fallen(self) -> bool:
        """The last step ended in a fall (or numerical instability)."""
        return bool(self._state[3])

    @fallen.setter
    def fallen(self, value: bool) -> None:
        self._state[3] = float(value)

    def _make_native(self) -> kernel.SkillStep:
        d, batch, r, reward = self.data, single_batch(self.idx), self._ranges, self.cfg.reward
        mid, half = 0.5 * (r[:, 0] + r[:, 1]), 0.5 * (r[:, 1] - r[:, 0])  # as workers.body.action_to_target
        arrays = {
            "ctrl": d.ctrl, "ctrl_idx": np.ascontiguousarray(self.idx.ctrl, dtype=np.int64), "xpos": d.xpos,
            "xmat": d.xmat, "qpos": d.qpos, "qvel": d.qvel, "site_xpos": d.site_xpos, "qpos_idx": batch.qpos_idx,
            "qvel_idx": batch.qvel_idx, "ee_idx": batch.end_effectors, "hand_sites": self._hand_sites.astype(np.int64),
            "bad_ground": np.ascontiguousarray(self._bad_ground_geom), "scales": np.ascontiguousarray(self._residual_scales),
            "lo": np.ascontiguousarray(r[:, 0]), "hi": np.ascontiguousarray(r[:, 1]), "mid": mid, "half": half,
            "state": self._state,
        }  # fmt: skip
        params = {
            "root_body": self.idx.root_body, "floor_geom": self._floor, "absolute": float(self.cfg.action_mode == "absolute"),
            "dt": self.cfg.control_dt, "ref_dt": self.cfg.control_dt, "w_task": reward.w_task, "w_root": reward.w_root,
            "w_hands": reward.w_hands, "w_precision": reward.w_precision, "a_root": reward.a_root,
            "a_hand": reward.a_hand, "a_precision": reward.a_precision, "fall_height": FALL_ROOT_HEIGHT,
            "upright_height": self.cfg.upright_height, "unstable_qvel": _UNSTABLE_QVEL,
        }  # fmt: skip
        return kernel.SkillStep(arrays, params)

    @property
    def batch_step(self) -> BatchHandle | None:
        """What :class:`workers.training.batched_vec.BatchedVecEnv` needs to step this env natively (None in
        tie mode, which steps in Python: use the 'threaded' or 'dummy' VecEnv)."""
        if self.cfg.ties is not None:
            return None
        return BatchHandle(self._native, self.model._address, self.data._address, int(self.cfg.substeps))

    # --- episode ---------------------------------------------------------------------------------
    def _get_reference(self, height: float) -> Reference:
        key = round(height, 3)
        ref = self._ref_cache.get(key)
        if ref is None:
            ref = self.library.reference(key, self.cfg.control_dt)
            if len(self._ref_cache) > 512:
                self._ref_cache.clear()
            self._ref_cache[key] = ref
        return ref

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        options = options or {}
        lo, hi = self.cfg.height_range
        if self.heights is not None and "height" not in options:
            height = self.heights.draw(rng)
        else:  # drawn even when the height is given, so every later draw of the episode stays where it was
            drawn = float(rng.uniform(lo, hi))
            height = float(options.get("height", drawn))
        self.height = height
        ref = self._get_reference(height)
        self.reference = ref
        rsi = bool(options.get("rsi", rng.random() < self.cfg.rsi_prob))
        t_start = self.start_time(ref)
        t0 = float(rng.uniform(t_start, self.cfg.rsi_max_phase * ref.duration)) if rsi else t_start
        t0 = float(options.get("start_time", t0))
        i0 = ref.index(t0)
        mujoco.mj_resetData(self.model, self.data)
        qpos = ref.qpos[i0].copy()
        # Heading and position noise: rotate the whole reference frame about the start position.
        yaw = float(rng.uniform(-self.cfg.start_yaw_noise, self.cfg.start_yaw_noise))
        shift = rng.uniform(-self.cfg.start_noise_m, self.cfg.start_noise_m, size=2)
        self._frame_yaw = yaw
        self._frame_shift = shift
        qpos[:3] = self._to_world(qpos[:3])
        qpos[3:7] = _quat_mul(_yaw_quat(yaw), qpos[3:7])
        self.data.qpos[:] = qpos
        if i0 + 1 < ref.qpos.shape[0]:
            nxt = ref.qpos[i0 + 1].copy()
            nxt[:3] = self._to_world(nxt[:3])
            nxt[3:7] = _quat_mul(_yaw_quat(yaw), nxt[3:7])
            mujoco.mj_differentiatePos(self.model, self.data.qvel, ref.dt, qpos, nxt)
        self.data.ctrl[self.idx.ctrl] = np.clip(qpos[7:], self._ranges[:, 0], self._ranges[:, 1])
        mujoco.mj_forward(self.model, self.data)
        self._task_yaw, self._task_shift = (yaw, shift) if self.cfg.start_noise == "rigid" else (0.0, np.zeros(2))
        center = self._task_to_world(ref.tie_point)
        self.area = WorkArea(
            center=(float(center[0]), float(center[1]), float(center[2])),
            half_size=self.cfg.area_half_size,
            yaw=self._task_yaw,
            work_s=self.cfg.work_s,
        )
        self.t = i0 * ref.dt
        tie0, _ = ref.tie_interval
        self.progress = min(1.0, max(0.0, (self.t - tie0) / self.cfg.work_s)) if self.t > t_start else 0.0
        self.fallen = False
        self.in_area = hands_in_area(self.data.site_xpos[self._hand_sites], self.area)
        self._episode_end = ref.duration + self.cfg.end_slack_s
        self.t_start = self.t
        a = self.area
        episode = np.array([*a.center, math.cos(a.yaw), math.sin(a.yaw), *a.half_size, a.work_s, self._episode_end,
                            ref.duration], dtype=np.float64)
        self._native.set_episode(np.ascontiguousarray(ref.qpos, dtype=np.float64), episode)
        info: dict[str, Any] = {"height": height, "rsi": rsi, "start_time": self.t}
        if self.cfg.ties is not None:
            info.update(self._reset_ties(ref, height, rng, options))
        return self._obs(), info

    def _reset_ties(self, ref: Reference, height: float, rng: np.random.Generator,
                    options: dict[str, Any]) -> dict[str, Any]:
        """Tie mode: lay out this episode's tie points around the reference's tie point (drawn after every
        draw of the one-point episode, so its random stream is unchanged) and aim at the first."""
        tc = self.cfg.ties
        assert tc is not None
        count = int(options.get("ties", rng.integers(tc.count[0], tc.count[1] + 1)))
        spacing = float(options.get("spacing", rng.uniform(*tc.spacing_m)))
        cycle = float(options.get("cycle_s", rng.uniform(*tc.cycle_s)))
        local = layout(ref.tie_point, count, spacing, vertical=height >= tc.vertical_from_m)
        self.ties = TieSequence(np.array([self._task_to_world(p) for p in local]), cycle)
        tie0, tie1 = ref.tie_interval
        if self.t >= tie1:  # an RSI start in the rise: the area's ties are done, the episode practises rising
            self.ties.index = count
        elif self.t > tie0:  # inside the tie phase: the clock holds at its start (the tie posture)
            self.t = self.t_start = tie0
        self._reach_delta = np.zeros(NUM_JOINTS)
        if self._feedback is not None:
            self._feedback.reset()
        self._reach = None
        if tc.reach_reference:
            if self._ik_data is None:
                self._ik_data = mujoco.MjData(self.model)
            hold = ref.qpos[ref.index(ref.tie_interval[0])]
            self._reach = reach_offsets(self.model, self._ik_data, hold, local, tc.tool_index, tc.reach_gravity)
        p = self.ties.current
        self.area = WorkArea(center=(float(p[0]), float(p[1]), float(p[2])), half_size=self.cfg.area_half_size,
                             yaw=self.area.yaw, work_s=cycle)
        self.progress = self.ties.fraction
        self.in_area = self._tie_working()
        self._elapsed = 0.0
        self._budget_s = (max(tie1, self.t) - self.t + count * (cycle + tc.reach_allow_s)
                          + ref.duration - tie1 + self.cfg.end_slack_s)
        return {"ties": count, "spacing_m": spacing, "cycle_s": cycle}

    def _tie_working(self) -> bool:
        """Tie mode: tool hand within the reach tolerance of the current point, holding hand in its box."""
        tc, ties = self.cfg.ties, self.ties
        assert tc is not None and ties is not None
        if ties.all_done:
            return False
        return tie_working(self.data.site_xpos[self._hand_sites], ties.current, tc, self.area.half_size, self.area.yaw)

    def start_time(self, ref: Reference) -> float:
        """Reference time [s] at which a default episode starts (the start of ``cfg.start_phase``)."""
        return float(ref.phase_times[PHASE_ORDER.index(self.cfg.start_phase)])

    def _to_world(self, p: np.ndarray) -> np.ndarray:
        """A point of the reference frame where the (noisy) start puts the body."""
        c, s = math.cos(self._frame_yaw), math.sin(self._frame_yaw)
        return np.array([c * p[0] - s * p[1] + self._frame_shift[0], s * p[0] + c * p[1] + self._frame_shift[1], p[2]])

    def _task_to_world(self, p: np.ndarray) -> np.ndarray:
        """A point of the reference frame where the work area lies (with the body, or without its start noise)."""
        c, s = math.cos(self._task_yaw), math.sin(self._task_yaw)
        return np.array([c * p[0] - s * p[1] + self._task_shift[0], s * p[0] + c * p[1] + self._task_shift[1], p[2]])

    # --- stepping --------------------------------------------------------------------------------
    def targets(self, action: np.ndarray) -> np.ndarray:
        """PD targets [rad] for an action under the configured action mode."""
        if self.cfg.action_mode == "absolute":
            return action_to_target(action)
        assert self.reference is not None
        return residual_to_target(action, self.reference.joints(self.t), self._residual_scales, self._ranges)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control step in the native kernel; the same numbers as :meth:`step_python` (tie mode: in
        Python, :meth:`step_ties`)."""
        if self.cfg.ties is not None:
            out = self.step_ties(action)
            if out[2] or out[3]:
                self.episode_end(out[4])
            return out
        a = np.asarray(action)
        if a.dtype not in (np.float32, np.float64) or not a.flags.c_contiguous:
            a = np.ascontiguousarray(a, dtype=np.float64)
        self._native.ctrl(a)
        mujoco.mj_step(self.model, self.data, nstep=self.cfg.substeps)
        obs = np.empty(OBS_DIM, dtype=np.float32)
        reward, terminated, truncated, info = self._native.post(self.data.contact.geom, obs)
        if terminated or truncated:
            self.episode_end(info)
        return obs, reward, terminated, truncated, info

    def episode_end(self, info: dict[str, Any]) -> None:
        """An episode ended with ``info`` (its last step's): reports it to the adaptive height sampler.
        :meth:`step` calls it; a VecEnv that steps the kernel itself calls it for each finished episode."""
        if self.heights is not None:
            self.heights.record(self.height, bool(info.get("is_success", False)))

    def step_python(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The reference step in Python (what :meth:`step` computes natively)."""
        self.data.ctrl[self.idx.ctrl] = self.targets(np.asarray(action, dtype=np.float64))
        mujoco.mj_step(self.model, self.data, nstep=self.cfg.substeps)
        self.t += self.cfg.control_dt
        hands = self.data.site_xpos[self._hand_sites]
        self.in_area = hands_in_area(hands, self.area)
        self.progress = advance_progress(self.progress, self.in_area, self.cfg.control_dt, self.area)
        finished = self.progress >= 1.0
        root = self.data.xpos[self.idx.root_body]
        terms = task_reward_terms(root, hands, np.asarray(self.area.center), finished, self.cfg.reward)
        reward = float(sum(terms.values()))
        unstable = self._check_fall()
        truncated = (not self.fallen) and self.t >= self._episode_end - 1e-9
        upright = float(root[2]) > self.cfg.upright_height
        info = self._step_info(terms, hands)
        if self.fallen or truncated:
            info["is_success"] = bool(finished and upright and not self.fallen)
        obs = self._obs() if not unstable else np.zeros(OBS_DIM, dtype=np.float32)
        return obs, reward, self.fallen, truncated, info

    def step_ties(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control step in tie mode.

        The reference clock holds at the start of its tie phase while ties remain (the worker keeps the tie
        posture, still: the demonstrator's tying motion is left out, the reach moves the hands) and jumps to
        the phase's end when the last tie is done (the worker rises); the episode's time limit is on elapsed
        time (:meth:`_reset_ties`).
        """
        tc, ties, ref, dt = self.cfg.ties, self.ties, self.reference, self.cfg.control_dt
        assert tc is not None and ties is not None and ref is not None
        a = np.asarray(action, dtype=np.float64)
        if self.cfg.action_mode == "absolute":
            target = action_to_target(a)
        else:
            target = residual_to_target(a, self.reach_reference(), self._residual_scales, self._ranges)
        self.data.ctrl[self.idx.ctrl] = target
        mujoco.mj_step(self.model, self.data, nstep=self.cfg.substeps)
        tie0, tie1 = ref.tie_interval
        self._elapsed += dt
        self.t = (min(self.t + dt, tie0) if self.t < tie0 else self.t) if not ties.all_done else self.t + dt
        working = self._tie_working()
        point = ties.current.copy()
        completed = ties.advance(working, dt, self._elapsed)
        if completed:
            p = ties.current
            self.area = WorkArea(center=(float(p[0]), float(p[1]), float(p[2])), half_size=self.area.half_size,
                                 yaw=self.area.yaw, work_s=self.area.work_s)
            if ties.all_done:
                self.t = max(self.t, tie1)
        self.in_area = working
        self.progress = ties.fraction
        finished = ties.all_done
        hands = self.data.site_xpos[self._hand_sites]
        root = self.data.xpos[self.idx.root_body]
        terms = tie_reward_terms(root, hands, tc.tool_index, point, finished, completed, self.cfg.reward, tc.w_tie)
        reward = float(sum(terms.values()))
        unstable = self._check_fall()
        # Ends at the time limit, or once the ties are done and the reference has risen and run its slack.
        ended = self._elapsed >= self._budget_s - 1e-9 or (finished and self.t >= self._episode_end - 1e-9)
        truncated = (not self.fallen) and ended
        upright = float(root[2]) > self.cfg.upright_height
        info = self._step_info(terms, hands)
        info.update({
            "elapsed": self._elapsed,
            "tool_dist": float(np.sqrt(np.sum((hands[tc.tool_index] - point) ** 2))),
            "ties_done": ties.index,
            "ties": ties.count,
            "tie_finished": completed,
        })
        if self.fallen or truncated:
            info["is_success"] = bool(finished and upright and not self.fallen)
            info["tie_done_at"] = list(ties.done_at)
        obs = self._obs() if not unstable else np.zeros(OBS_DIM, dtype=np.float32)
        return obs, reward, self.fallen, truncated, info

    def reach_reference(self) -> np.ndarray:
        """Tie mode: the reference joints now (28,) [rad] plus the reach toward the current tie point.

        The reach offset (:func:`workers.tie_points.reach_offsets`) fades in over the lowering, follows the
        current point with time constant ``reach_tau_s`` and fades out once every tie is done (with
        ``reach_retract_tau_s`` when set); with
        ``reach_feedback_per_s`` the arms' closed-loop offset (:class:`workers.tie_points.ReachFeedback`) is
        added once the tie posture is reached. Advanced once per call (one control step).
        """
        ref, ties, tc = self.reference, self.ties, self.cfg.ties
        assert ref is not None and ties is not None and tc is not None
        joints = ref.joints(self.t)
        if self._reach is not None:
            reach_step(self._reach_delta, self._reach[min(ties.index, ties.count - 1)], ties.all_done, self.t,
                       float(ref.phase_times[PHASE_ORDER.index("lower")]), ref.tie_interval[0], self.cfg.control_dt,
                       tc.retract_tau_s(ties.all_done))
            joints = joints + self._reach_delta
        if self._feedback is None:
            return joints
        # Closed loop once the tie posture is reached and while ties remain (ReachFeedback).
        targets = feedback_targets(ties.current, not ties.all_done, self.t, ref.tie_interval[0], self.area.yaw,
                                   tc.tool_index)
        return self._feedback.apply(self.model, self.data, self._hand_sites, self.idx.qvel_joints, targets, joints,
                                    self._ranges, self.cfg.control_dt, tc.retract_tau_s(ties.all_done))

    def _check_fall(self) -> bool:
        """Set :attr:`fallen` after a step (a fall, or a numerically unstable state); True if unstable."""
        qpos, qvel = self.data.qpos, self.data.qvel
        # qpos·qpos is finite iff every entry is; max |qvel| without a temporary (NaN stays "not > 200").
        unstable = not math.isfinite(float(qpos @ qpos)) or max(float(qvel.max()), -float(qvel.min())) > _UNSTABLE_QVEL
        self.fallen = unstable or self._has_fallen()
        return unstable

    def _step_info(self, terms: dict[str, float], hands: np.ndarray) -> dict[str, Any]:
        """The info dict every step returns: reward terms, progress, hands flag, fall, clock, hand distance."""
        return {
            "reward_terms": terms,
            "progress": self.progress,
            "in_area": self.in_area,
            "fallen": self.fallen,
            "t": self.t,
            "hand_dist": _farther_hand_distance(hands, self.area.center),
        }

    def _has_fallen(self) -> bool:
        if self.data.xpos[self.idx.root_body][2] < FALL_ROOT_HEIGHT:
            return True
        n = self.data.ncon
        if n == 0:
            return False
        floor, bad = self._floor, self._bad_ground
        for g0, g1 in self.data.contact.geom[:n].tolist():  # a handful of contacts: a loop beats numpy
            if (g0 == floor and bad[g1]) or (g1 == floor and bad[g0]):
                return True
        return False

    def _obs(self) -> np.ndarray:
        ref = self.reference
        phase = self.t / ref.duration if ref is not None else 0.0
        return observation(self.data, self.idx, np.asarray(self.area.center), self.progress, self.in_area, phase)


def _farther_hand_distance(hands: np.ndarray, center: tuple[float, float, float]) -> float:
    """Distance of the farther hand from ``center`` [m] (hands (2, 3))."""
    cx, cy, cz = center
    return max(math.sqrt((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) for x, y, z in hands.tolist())


def residual_to_target(
    action: np.ndarray, reference_joints: np.ndarray, scale: np.ndarray | float, ranges: np.ndarray
) -> np.ndarray:
    """PD targets = reference + scale·action (per-joint scale), clipped to the joint ranges [rad]."""
    return np.clip(reference_joints + scale * np.clip(action, -1.0, 1.0), ranges[:, 0], ranges[:, 1])


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, a, b)
    return out
