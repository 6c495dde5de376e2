"""The site world: a PettingZoo ``ParallelEnv`` with N workers and M work areas in one MuJoCo model.

Workers are copies of the humanoid (``workers/assets/humanoid.xml``) composed with ``mujoco.MjSpec``
(:func:`workers.world_config.build_world_spec`); agent ``w{i}`` is the body prefixed ``w{i}_``. Per
worker the observation and action are those of the skill env: the observation rows of
:func:`workers.observation.observation` (one native function, ``features_row`` in
``workers/_kernel.c``) and normalised absolute PD targets, mid + ½·range·a as in
:func:`workers.body.action_to_target`. Work areas are visual-only boxes, red until finished, green
after. Different workers collide with each other; a worker's own geoms do not.

The per-step work runs in the native kernel (:class:`workers.kernel.World`), which holds the buffers
of ``MjData`` and of this object's state arrays: those arrays are only ever written in place. Rare
paths (an area finishing, contact events) stay in Python.

Per step, ``infos[agent]`` holds ``area`` (index or -1), ``progress``, ``in_area``, ``reward_terms``
(they sum to the reward) and ``events``: small dicts ``{"kind": "area_finished", "area": j}``,
``{"kind": "fell"}``, ``{"kind": "collision", "other": agent, "force": newtons}``.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from workers import kernel
from workers.body import (
    FALL_ROOT_HEIGHT,
    NUM_JOINTS,
    STAND_ROOT_HEIGHT,
    BodyIndex,
    joint_ranges,
    target_to_action,
)
from workers.errors import ConfigError
from workers.observation import OBS_DIM, WorkerBatch, observations
from workers.world_config import AREA_RGBA_DONE, AREA_RGBA_OPEN, WorldConfig, build_world_spec, yaw_quat

#: A worker whose largest joint speed exceeds this is numerically unstable and counts as fallen [rad/s].
UNSTABLE_QVEL = 200.0
Obs = dict[str, np.ndarray]
Info = dict[str, dict[str, Any]]


class SiteWorld(ParallelEnv):  # type: ignore[misc]
    """N humanoid workers and M work areas; assign areas, step all workers together."""

    metadata = {"name": "site_world_v0", "render_modes": []}

    def __init__(self, config: WorldConfig | None = None) -> None:
        self.config = cfg = config or WorldConfig()
        self.model = build_world_spec(cfg).compile()
        self.data = mujoco.MjData(self.model)
        self.render_mode = None
        self.max_cycles = cfg.max_cycles  # PettingZoo's api test sets this attribute
        n, m = cfg.n_workers, len(cfg.areas)
        self.n_workers, self.n_areas = n, m
        self.possible_agents = [f"w{i}" for i in range(n)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.bodies = tuple(BodyIndex.from_model(self.model, f"w{i}_") for i in range(n))
        self._batch = WorkerBatch.of(self.bodies)
        self._ranges = joint_ranges()
        self._dt = cfg.control_dt
        self._substeps = cfg.substeps
        self._build_addresses()
        self._build_areas()
        # One space object per agent, returned as is on every call (PettingZoo seeds each on its own).
        self._obs_spaces = {a: spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32) for a in self.possible_agents}
        self._act_spaces = {a: spaces.Box(-1.0, 1.0, shape=(NUM_JOINTS,), dtype=np.float32) for a in self.possible_agents}
        self._rng = np.random.default_rng()
        self._alive = np.zeros(n, dtype=bool)
        self._fallen = np.zeros(n, dtype=bool)  # fall flags of the previous step
        self._fallen_now = np.zeros(n, dtype=bool)  # fall flags of this step (kernel post, contact slow path)
        self._in_area = np.zeros(n, dtype=bool)  # both hands in the assigned area, this step
        self._action = np.zeros((n, NUM_JOINTS))
        self._time = 0.0
        self._cycles = 0
        self._idle = np.zeros(n, dtype=bool)  # in_area with no work
        task = cfg.task
        # exp kernels of root, hand_l, hand_r (Eq. 3-4), then hand_l, hand_r with the precision exponent
        self._neg_a = -np.array([task.a_root, task.a_hand, task.a_hand, task.a_precision, task.a_precision])
        # (5,) kernels @ _term_w = [task_root, task_hands, task_precision] (each kernel halved, weighted).
        self._term_w = np.zeros((5, 3))
        self._term_w[0, 0] = task.w_task * task.w_root / 2.0
        self._term_w[1:3, 1] = task.w_task * task.w_hands / 2.0
        self._term_w[3:5, 2] = task.w_task * task.w_precision / 2.0
        self._alloc_tasks()
        self._clear_tasks()
        self._kernel = self._make_kernel()

    # --- construction ----------------------------------------------------------------------------
    def _build_addresses(self) -> None:
        model, data, n = self.model, self.data, self.n_workers
        b = self._batch
        if not (isinstance(b.roots, slice) and isinstance(b.qpos, slice) and isinstance(b.qvel, slice)):
            raise RuntimeError("composed world has an irregular address layout; expected one block per worker")
        self._qpos_adr = np.arange(b.qpos.start, b.qpos.stop).reshape(n, -1)
        self._qvel_adr = np.arange(b.qvel.start, b.qvel.stop).reshape(n, -1)
        self._ctrl_adr = np.stack([w.ctrl for w in self.bodies])
        # A persistent view into MjData (its buffers never move): reading it costs no gather.
        self._root = data.xpos[b.roots]  # (N, 3) root positions
        # Site ids of root, hand_l, hand_r per worker (task reward and hands-in-area), (N, 3).
        self._task_sites = np.array([[w.sites[k] for k in ("root", "hand_l", "hand_r")] for w in self.bodies], dtype=np.int64)
        # Contact checks. Fast path: code floor 0, worker geom allowed on the ground 1, other worker geom 3,
        # so a contact pair sums to 1 only for (floor, allowed); any other pair sums to >= 2. A terminated
        # worker's geoms all get code 1: its body on the floor is not news, touching a live worker still is.
        # Slow path: kind -2 other, -1 floor, i for worker i's allowed geoms, n + i for its others.
        kind = np.full(model.ngeom, -2, dtype=np.int64)
        kind[model.geom("floor").id] = -1
        for i, w in enumerate(self.bodies):
            for g in w.geom_ids:
                kind[g] = i if int(model.geom_bodyid[g]) in w.ground_ok_bodies else n + i
        self._geom_kind = kind
        self._geom_code_live = np.where(kind < 0, 0, np.where(kind < n, 1, 3))
        self._geom_code = self._geom_code_live.copy()

    def _build_areas(self) -> None:
        areas, m = self.config.areas, self.n_areas
        self._area_geom = np.array([self.model.geom(f"area{j}").id for j in range(m)], dtype=np.int64)
        self._area_center = np.array([a.center for a in areas], dtype=np.float64).reshape(m, 3)
        self._area_half = np.array([a.half_size for a in areas], dtype=np.float64).reshape(m, 3)
        # v @ rot expresses a world vector v in the area frame (as workers.tasks.points_in_area does).
        rot = np.zeros((m, 3, 3))
        for j, a in enumerate(areas):
            c, s = math.cos(a.yaw), math.sin(a.yaw)
            rot[j] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        self._area_rot = rot
        # One extra slot (index -1) stands for "no area": progress 0, never finished.
        self._progress = np.zeros(m + 1)
        self._finished = np.zeros(m + 1, dtype=bool)

    def _alloc_tasks(self) -> None:
        n = self.n_workers
        self._assigned = np.full(n, -1, dtype=np.int64)
        self._has_area = np.zeros(n, dtype=bool)
        self._assign_t = np.zeros(n)
        self._inv_phase = np.zeros(n)  # 1 / phase duration [1/s]; 0 when unassigned
        self._w_center = np.zeros((n, 3))
        self._w_half = np.full((n, 3), -1.0)  # area half extents; negative (never inside) when unassigned
        self._w_rot = np.tile(np.eye(3), (n, 1, 1))
        self._open = np.zeros((n, 1))  # 1 for workers with an unfinished area (approach terms count)
        self._done = np.zeros(n)  # ω^T for workers whose area is finished (R^T = 1), else 0

    def _clear_tasks(self) -> None:
        """No worker has work; every area is open (in place: the kernel holds these buffers)."""
        self._assigned[:] = -1
        self._has_area[:] = False
        self._assign_t[:] = 0.0
        self._inv_phase[:] = 0.0
        self._w_center[:] = 0.0
        self._w_half[:] = -1.0
        self._w_rot[:] = np.eye(3)
        self._n_assigned = 0
        self._open[:] = 0.0
        self._done[:] = 0.0
        self._progress[:] = 0.0
        self._finished[:] = False
        self.model.geom_rgba[self._area_geom] = AREA_RGBA_OPEN

    def _make_kernel(self) -> kernel.World:
        """The native per-step kernel over MjData's buffers and this world's state arrays."""
        d, b, r = self.data, self._batch, self._ranges
        arrays = {
            "xpos": d.xpos, "xmat": d.xmat, "qpos": d.qpos, "qvel": d.qvel, "site_xpos": d.site_xpos,
            "ctrl": d.ctrl, "roots": b.root_idx, "qpos_idx": b.qpos_idx, "qvel_idx": b.qvel_idx,
            "ee_idx": b.end_effectors, "ctrl_adr": np.ascontiguousarray(self._ctrl_adr, dtype=np.int64),
            "task_sites": self._task_sites,
            "mid": np.ascontiguousarray(0.5 * (r[:, 0] + r[:, 1])),  # as workers.body.action_to_target
            "half": np.ascontiguousarray(0.5 * (r[:, 1] - r[:, 0])),
            "action": self._action, "w_center": self._w_center, "w_half": self._w_half, "w_rot": self._w_rot,
            "assigned": self._assigned, "has_area": self._has_area, "assign_t": self._assign_t,
            "inv_phase": self._inv_phase, "progress": self._progress, "finished": self._finished,
            "open": self._open, "done": self._done, "alive": self._alive, "fallen": self._fallen,
            "fallen_now": self._fallen_now, "geom_code": self._geom_code,
            "work_s": np.array([a.work_s for a in self.config.areas], dtype=np.float64),
            "in_area": self._in_area,
        }  # fmt: skip
        params = {
            "dt": self._dt, "neg_a": self._neg_a, "term_w": self._term_w, "w_task": self.config.task.w_task,
            "fall_height": FALL_ROOT_HEIGHT, "unstable_qvel": UNSTABLE_QVEL,
            "terminate": float(self.config.terminate_on_fall),
        }  # fmt: skip
        return kernel.World(arrays, params)

    def _update_masks(self) -> None:
        """Refresh the per-worker reward masks after an assignment changed or an area finished."""
        fin = self._finished[self._assigned]
        self._open[:, 0] = self._has_area & ~fin
        self._done[:] = np.where(self._has_area & fin, self.config.task.w_task, 0.0)
        self._n_assigned = int(self._has_area.sum())

    # --- PettingZoo API --------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Obs, Info]:
        """Spawn every worker at its pose (plus noise from ``default_rng(seed)``); clear all work.

        ``options`` is accepted for the API and not used.
        """
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        cfg, rng, n = self.config, self._rng, self.n_workers
        mujoco.mj_resetData(self.model, self.data)
        poses = np.array(cfg.spawn_poses, dtype=np.float64)
        xy = poses[:, :2] + rng.uniform(-cfg.spawn_pos_noise_m, cfg.spawn_pos_noise_m, size=(n, 2))
        yaw = poses[:, 2] + rng.uniform(-cfg.spawn_yaw_noise_rad, cfg.spawn_yaw_noise_rad, size=n)
        joints = rng.uniform(-cfg.joint_noise_rad, cfg.joint_noise_rad, size=(n, NUM_JOINTS))
        joints = np.clip(joints, self._ranges[:, 0], self._ranges[:, 1])
        for i in range(n):
            self._write_pose(i, standing_qpos(xy[i, 0], xy[i, 1], yaw[i], joints[i]))
        mujoco.mj_forward(self.model, self.data)
        self._time, self._cycles = 0.0, 0
        self._clear_tasks()
        self._alive[:] = True
        self._geom_code[:] = self._geom_code_live
        self._fallen[:] = False
        self.agents = self.possible_agents[:]
        obs = self._observe(self._idle)
        infos = {a: self._info(i, [], (0.0, 0.0, 0.0, 0.0), False) for i, a in enumerate(self.agents)}
        return {a: obs[i] for i, a in enumerate(self.agents)}, infos

    def step(
        self, actions: dict[str, np.ndarray]
    ) -> tuple[Obs, dict[str, float], dict[str, bool], dict[str, bool], Info]:
        live = self.agents
        act, index, alive, k = self._action, self._index, self._alive, self._kernel
        for name, action in actions.items():
            i = index[name]
            if alive[i]:
                act[i] = action
        k.ctrl()
        data = self.data
        mujoco.mj_step(self.model, data, nstep=self._substeps)
        self._time += self._dt
        self._cycles += 1
        geom = data.contact.geom if data.ncon else None
        obs = np.empty((self.n_workers, OBS_DIM), dtype=np.float32)
        rewards, infos, finished, slow = k.post(obs, self._time, geom)
        if finished:
            self._areas_finished(finished, infos)
        if slow and geom is not None:
            self._contact_events(geom, self._fallen_now, infos)
        fell = k.falls(infos)
        done = self._cycles >= self.max_cycles
        if len(live) == self.n_workers:  # every agent live: live == possible_agents, in index order
            out = (
                dict(zip(live, obs, strict=True)),
                dict(zip(live, rewards, strict=True)),
                dict(zip(live, fell, strict=True)),
                dict.fromkeys(live, done),
                dict(zip(live, infos, strict=True)),
            )
        else:
            ids = [index[a] for a in live]
            out = (
                {a: obs[i] for a, i in zip(live, ids, strict=True)},
                {a: rewards[i] for a, i in zip(live, ids, strict=True)},
                {a: fell[i] for a, i in zip(live, ids, strict=True)},
                dict.fromkeys(live, done),
                {a: infos[i] for a, i in zip(live, ids, strict=True)},
            )
        if done:
            self.agents = []
        elif True in fell:
            self.agents = [a for a in live if not fell[index[a]]]
            for a in live:
                if fell[index[a]]:
                    alive[index[a]] = False
                    self._geom_code[self.bodies[index[a]].geom_ids] = 1
        return out

    # --- work areas --------------------------------------------------------------------------------
    def assign(self, agent: str, area_index: int, phase_duration_s: float, phase_offset_s: float = 0.0) -> None:
        """Give ``agent`` work area ``area_index``; its phase is (elapsed + ``phase_offset_s``) / ``phase_duration_s``.

        ``phase_offset_s`` [s] is the reference time already elapsed now (a skill that starts mid-reference,
        as the skill env does at its start phase); calling ``assign`` again re-times the phase only.
        """
        i = self._agent(agent)
        if not 0 <= area_index < self.n_areas:
            raise ConfigError(f"assign: area_index must be in [0, {self.n_areas}), got {area_index}")
        if not phase_duration_s > 0:
            raise ConfigError(f"assign: phase_duration_s must be > 0 [s], got {phase_duration_s}")
        self._assigned[i] = area_index
        self._has_area[i] = True
        self._assign_t[i] = self._time - phase_offset_s
        self._inv_phase[i] = 1.0 / phase_duration_s
        self._w_center[i] = self._area_center[area_index]
        self._w_half[i] = self._area_half[area_index]
        self._w_rot[i] = self._area_rot[area_index]
        self._update_masks()

    def unassign(self, agent: str) -> None:
        """Take ``agent``'s work area away (its observation's target becomes its own root)."""
        i = self._agent(agent)
        self._assigned[i] = -1
        self._has_area[i] = False
        self._inv_phase[i] = 0.0
        self._w_half[i] = -1.0
        self._update_masks()

    def assigned_area(self, agent: str) -> int:
        """Index of ``agent``'s work area, -1 if none."""
        return int(self._assigned[self._agent(agent)])

    def observe(self) -> Obs:
        """Observations of the live agents for the current state (e.g. right after ``set_pose``), no stepping."""
        obs = np.empty((self.n_workers, OBS_DIM), dtype=np.float32)
        self._kernel.observe(obs, self._time)
        return {a: obs[self._index[a]] for a in self.agents}

    @property
    def area_progress(self) -> np.ndarray:
        """Progress of every work area, (M,) in [0, 1] (a copy)."""
        return self._progress[:-1].copy()

    @property
    def area_finished(self) -> np.ndarray:
        """Which work areas are finished, (M,) bool (a copy)."""
        return self._finished[:-1].copy()

    @property
    def time(self) -> float:
        """Simulated time since reset [s]."""
        return self._time

    # --- kinematic placement ---------------------------------------------------------------------
    def place(self, agent: str, x: float, y: float, yaw: float) -> None:
        """Put ``agent`` in the default standing pose at (x, y) [m] facing ``yaw`` [rad], at rest."""
        self.set_pose(agent, standing_qpos(x, y, yaw, np.zeros(NUM_JOINTS)))

    def set_pose(self, agent: str, qpos: np.ndarray) -> None:
        """Set ``agent``'s 35 coordinates (root pos, root quat w-x-y-z, 28 joints [rad]) at rest.

        Velocities are zeroed, the PD targets follow the joints, and the fall flag is cleared; the
        kinematics are recomputed so observations read right away see the new pose. A terminated agent
        stays terminated (PettingZoo agents are not revived; use ``terminate_on_fall=False`` to recover).
        """
        i = self._agent(agent)
        qpos = np.asarray(qpos, dtype=np.float64)
        if qpos.shape != (7 + NUM_JOINTS,) or not np.all(np.isfinite(qpos)):
            raise ConfigError(f"set_pose: qpos must be {7 + NUM_JOINTS} finite numbers, got shape {qpos.shape}")
        self._write_pose(i, qpos)
        self._fallen[i] = False
        mujoco.mj_kinematics(self.model, self.data)

    def _write_pose(self, i: int, qpos: np.ndarray) -> None:
        q = qpos.copy()
        q[3:7] /= np.linalg.norm(q[3:7])
        self.data.qpos[self._qpos_adr[i]] = q
        self.data.qvel[self._qvel_adr[i]] = 0.0
        target = np.clip(q[7:], self._ranges[:, 0], self._ranges[:, 1])
        self.data.ctrl[self._ctrl_adr[i]] = target
        self._action[i] = np.clip(target_to_action(target, self._ranges), -1.0, 1.0)

    def _agent(self, agent: str) -> int:
        i = self._index.get(agent)
        if i is None:
            raise ConfigError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        return i

    # --- per-step internals (rare paths; the rest is in the kernel) --------------------------------
    def _areas_finished(self, areas: list[int], infos: list[dict[str, Any]]) -> None:
        """Areas the kernel marked finished this step (in order): colour them, tell their workers."""
        for j in areas:
            self.model.geom_rgba[self._area_geom[j]] = AREA_RGBA_DONE
            for k in np.flatnonzero(self._assigned == j).tolist():
                infos[k]["events"].append({"kind": "area_finished", "area": j})

    def _contact_events(self, geom: np.ndarray, fallen: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """Slow path: a body that must not touch the floor does (fall), or two workers touch."""
        n = self.n_workers
        kind = self._geom_kind[geom]
        hi, lo = kind.max(axis=1), kind.min(axis=1)
        bad = (lo == -1) & (hi >= n)
        fallen[hi[bad] - n] = True
        alive = self._alive[kind % n]  # (ncon, 2); only pairs with a live worker make collision events
        touching = np.flatnonzero((lo >= 0) & (alive[:, 0] | alive[:, 1]))
        if touching.size:
            self._collisions(touching, kind, infos)

    def _collisions(self, contacts: np.ndarray, kind: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """One collision event per touching pair of workers, with the summed normal force [N]."""
        n = self.n_workers
        force: dict[tuple[int, int], float] = {}
        wrench = np.zeros(6)
        for c in contacts.tolist():
            a, b = int(kind[c, 0]) % n, int(kind[c, 1]) % n
            mujoco.mj_contactForce(self.model, self.data, c, wrench)
            key = (min(a, b), max(a, b))
            force[key] = force.get(key, 0.0) + abs(float(wrench[0]))
        for (a, b), f in force.items():
            infos[a]["events"].append({"kind": "collision", "other": self.possible_agents[b], "force": f})
            infos[b]["events"].append({"kind": "collision", "other": self.possible_agents[a], "force": f})

    def _observe(self, in_area: np.ndarray) -> np.ndarray:
        has = self._has_area
        targets = self._w_center if self._n_assigned == self.n_workers else np.where(has[:, None], self._w_center, self._root)
        phase = (self._time - self._assign_t) * self._inv_phase
        return observations(self.data, self._batch, targets, self._progress[self._assigned], in_area, phase)

    def _info(self, i: int, events: list[dict[str, Any]], terms: Any, in_area: bool) -> dict[str, Any]:
        j = int(self._assigned[i])
        return {
            "area": j,
            "progress": float(self._progress[j]),
            "in_area": in_area,
            "reward_terms": {
                "task_root": terms[0], "task_hands": terms[1], "task_precision": terms[2], "task_done": terms[3],
            },  # fmt: skip
            "events": events,
        }


def standing_qpos(x: float, y: float, yaw: float, joints: np.ndarray) -> np.ndarray:
    """35 coordinates of a worker standing at (x, y) [m] facing ``yaw`` [rad] with ``joints`` [rad]."""
    return np.concatenate([[x, y, STAND_ROOT_HEIGHT], yaw_quat(yaw), joints])
