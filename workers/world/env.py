"""The site world: a PettingZoo ``ParallelEnv`` with N workers and M work areas in one MuJoCo model.

Workers are copies of the humanoid (``workers/assets/humanoid.xml``) composed with ``mujoco.MjSpec``
(:func:`workers.world.config.build_world_spec`); agent ``w{i}`` is the body prefixed ``w{i}_``. Per
worker the observation and action are those of the skill env: the observation rows of
:func:`workers.observation.observation` (one native function, ``features_row`` in
``workers/_kernel.c``) and normalised absolute PD targets, mid + ½·range·a as in
:func:`workers.body.action_to_target`. Work areas are visual-only boxes, red until finished, green
after. Different workers collide with each other; a worker's own geoms do not.

The per-step work runs in the native kernel (:mod:`workers.world.kernel`), which holds the buffers
of ``MjData`` and of this object's state arrays (:mod:`workers.world.state`): those arrays are only
ever written in place. The address tables are in :mod:`workers.world.layout`; the rare paths (an area
finishing, contact events) stay in Python (:mod:`workers.world.events`).

Per step, ``infos[agent]`` holds ``area`` (index or -1), ``progress``, ``in_area``, ``reward_terms``
(they sum to the reward) and ``events``: small dicts ``{"kind": "area_finished", "area": j}``,
``{"kind": "fell"}``, ``{"kind": "collision", "other": agent, "force": newtons}``.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from workers.body import NUM_JOINTS, STAND_ROOT_HEIGHT, BodyIndex, joint_ranges, target_to_action
from workers.errors import ConfigError
from workers.observation import OBS_DIM, WorkerBatch, observations
from workers.world.config import AREA_RGBA_DONE, AREA_RGBA_OPEN, WorldConfig, build_world_spec, yaw_quat
from workers.world.events import areas_finished, contact_events
from workers.world.kernel import UNSTABLE_QVEL, make_kernel
from workers.world.layout import AreaTable, WorkerLayout
from workers.world.state import WorkerFlags, WorkState

__all__ = ["UNSTABLE_QVEL", "Info", "Obs", "SiteWorld", "standing_qpos"]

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
        self._layout = WorkerLayout.of(self.model, self.data, self.bodies, self._batch)
        self._areas = AreaTable.of(self.model, cfg.areas)
        # One space object per agent, returned as is on every call (PettingZoo seeds each on its own).
        self._obs_spaces = {a: spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32) for a in self.possible_agents}
        self._act_spaces = {a: spaces.Box(-1.0, 1.0, shape=(NUM_JOINTS,), dtype=np.float32) for a in self.possible_agents}
        self._rng = np.random.default_rng()
        self._flags = WorkerFlags.zeros(n, self._layout.geom_code_live)
        # The step's hot loop writes these two (so do tests/test_kernel.py and benchmarks/bench_world.py).
        self._action, self._alive = self._flags.action, self._flags.alive
        self._idle = np.zeros(n, dtype=bool)  # in_area with no work
        self._time = 0.0
        self._cycles = 0
        self._work = WorkState(n, m)
        self._clear_work()
        self._kernel = make_kernel(
            self.data, self._batch, self._ranges, self._layout, self._areas, self._flags, self._work, cfg
        )

    def _clear_work(self) -> None:
        """No worker has work; every area is open (and red)."""
        self._work.clear()
        self.model.geom_rgba[self._areas.geom] = AREA_RGBA_OPEN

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
        self._clear_work()
        flags = self._flags
        flags.alive[:] = True
        flags.geom_code[:] = self._layout.geom_code_live
        flags.fallen[:] = False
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
            areas_finished(self.model, self._areas.geom, self._work.assigned, finished, infos)
        if slow and geom is not None:
            fallen_now, kinds = self._flags.fallen_now, self._layout.geom_kind
            contact_events(self.model, data, geom, kinds, alive, fallen_now, self.possible_agents, infos)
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
                    self._flags.geom_code[self.bodies[index[a]].geom_ids] = 1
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
        phase_start_s, inv_phase = self._time - phase_offset_s, 1.0 / phase_duration_s
        self._work.assign(i, area_index, self._areas, phase_start_s, inv_phase, self.config.task.w_task)

    def unassign(self, agent: str) -> None:
        """Take ``agent``'s work area away (its observation's target becomes its own root)."""
        self._work.unassign(self._agent(agent), self.config.task.w_task)

    def assigned_area(self, agent: str) -> int:
        """Index of ``agent``'s work area, -1 if none."""
        return int(self._work.assigned[self._agent(agent)])

    def observe(self) -> Obs:
        """Observations of the live agents for the current state (e.g. right after ``set_pose``), no stepping."""
        obs = np.empty((self.n_workers, OBS_DIM), dtype=np.float32)
        self._kernel.observe(obs, self._time)
        return {a: obs[self._index[a]] for a in self.agents}

    @property
    def area_progress(self) -> np.ndarray:
        """Progress of every work area, (M,) in [0, 1] (a copy)."""
        return self._work.progress[:-1].copy()

    @property
    def area_finished(self) -> np.ndarray:
        """Which work areas are finished, (M,) bool (a copy)."""
        return self._work.finished[:-1].copy()

    def set_area_progress(self, area_index: int, progress: float) -> bool:
        """Set area ``area_index``'s progress [0-1] from outside the kernel (tie-by-tie work, whose areas the
        executor advances itself; give such areas ``work_s`` = inf so the kernel never does). Reaching 1
        finishes the area as the kernel would (reward masks, done colour); True if it finished now."""
        if not 0 <= area_index < self.n_areas:
            raise ConfigError(f"set_area_progress: area_index must be in [0, {self.n_areas}), got {area_index}")
        w = self._work
        w.progress[area_index] = min(1.0, max(0.0, float(progress)))
        if w.progress[area_index] < 1.0 or w.finished[area_index]:
            return False
        w.finished[area_index] = True
        w.update_masks(self.config.task.w_task)
        self.model.geom_rgba[self._areas.geom[area_index]] = AREA_RGBA_DONE
        return True

    def set_target(self, agent: str, point: np.ndarray) -> None:
        """Move ``agent``'s work target (its area centre in the observation and the task reward) to ``point``
        (3,) [m]: the current tie point of tie-by-tie work."""
        self._work.w_center[self._agent(agent)] = np.asarray(point, dtype=np.float64)

    @property
    def time(self) -> float:
        """Simulated time since reset [s]."""
        return self._time

    # --- kinematic placement ---------------------------------------------------------------------
    def place(self, agent: str, x: float, y: float, yaw: float) -> None:
        """Put ``agent`` in the default standing pose at (x, y) [m] facing ``yaw`` [rad], at rest."""
        self.set_pose(agent, standing_qpos(x, y, yaw, np.zeros(NUM_JOINTS)))

    def set_pose(self, agent: str, qpos: np.ndarray, qvel: np.ndarray | None = None) -> None:
        """Set ``agent``'s 35 coordinates (root pos, root quat w-x-y-z, 28 joints [rad]), at rest or moving with
        ``qvel`` (34 velocities: root linear [m/s, world], root angular [rad/s, local], joints [rad/s]).

        Velocities are zeroed (or set to ``qvel``), the PD targets follow the joints, and the fall flag is cleared; the
        kinematics are recomputed so observations read right away see the new pose. A terminated agent
        stays terminated (PettingZoo agents are not revived; use ``terminate_on_fall=False`` to recover).
        """
        i = self._agent(agent)
        qpos = np.asarray(qpos, dtype=np.float64)
        if qpos.shape != (7 + NUM_JOINTS,) or not np.all(np.isfinite(qpos)):
            raise ConfigError(f"set_pose: qpos must be {7 + NUM_JOINTS} finite numbers, got shape {qpos.shape}")
        self._write_pose(i, qpos)
        if qvel is not None:
            qvel = np.asarray(qvel, dtype=np.float64)
            if qvel.shape != (6 + NUM_JOINTS,) or not np.all(np.isfinite(qvel)):
                raise ConfigError(f"set_pose: qvel must be {6 + NUM_JOINTS} finite numbers, got shape {qvel.shape}")
            self.data.qvel[self._layout.qvel_adr[i]] = qvel
        self._flags.fallen[i] = False
        mujoco.mj_kinematics(self.model, self.data)

    def _write_pose(self, i: int, qpos: np.ndarray) -> None:
        q = qpos.copy()
        q[3:7] /= np.linalg.norm(q[3:7])
        lay = self._layout
        self.data.qpos[lay.qpos_adr[i]] = q
        self.data.qvel[lay.qvel_adr[i]] = 0.0
        target = np.clip(q[7:], self._ranges[:, 0], self._ranges[:, 1])
        self.data.ctrl[lay.ctrl_adr[i]] = target
        self._action[i] = np.clip(target_to_action(target, self._ranges), -1.0, 1.0)

    def _agent(self, agent: str) -> int:
        i = self._index.get(agent)
        if i is None:
            raise ConfigError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        return i

    # --- Python-side observations and infos (reset, tests) -----------------------------------------
    def _observe(self, in_area: np.ndarray) -> np.ndarray:
        w = self._work
        targets, phase = w.targets(self._layout.root), w.phase(self._time)
        return observations(self.data, self._batch, targets, w.progress[w.assigned], in_area, phase)

    def _info(self, i: int, events: list[dict[str, Any]], terms: Any, in_area: bool) -> dict[str, Any]:
        j = int(self._work.assigned[i])
        return {
            "area": j,
            "progress": float(self._work.progress[j]),
            "in_area": in_area,
            "reward_terms": {
                "task_root": terms[0], "task_hands": terms[1], "task_precision": terms[2], "task_done": terms[3],
            },  # fmt: skip
            "events": events,
        }


def standing_qpos(x: float, y: float, yaw: float, joints: np.ndarray) -> np.ndarray:
    """35 coordinates of a worker standing at (x, y) [m] facing ``yaw`` [rad] with ``joints`` [rad]."""
    return np.concatenate([[x, y, STAND_ROOT_HEIGHT], yaw_quat(yaw), joints])
