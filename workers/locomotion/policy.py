"""The learned walk for the physics executor: load a model folder, then PD targets for N walkers per step.

Usage (one control step of ``dt`` for all walking workers at once)::

    walk = WalkSkill.load("models/walk")
    ctl = walk.controller(n_workers)
    ctl.start(i, path_xy)                 # when worker i starts walking a path (K, 2) from its position
    targets, status = ctl.step(motion, root_xy, yaw)   # every control step, all workers
    # motion (N, MOTION_DIM): workers.observation.motion_features_batch(data, batch) after mj_step
    # root_xy (N, 2) [m], yaw (N,) [rad]; targets (N, 28) PD targets [rad] -> data.ctrl
    # status.arrived[i]: stood still within goal_m of the goal for settle_s (the walk is done)

Workers that are not walking (``active`` False) get their rows ignored (targets = zeros). Inference is one
batched MLP forward pass in numpy-free torch (one thread suffices).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from workers.body import NUM_JOINTS, joint_ranges
from workers.errors import ModelFileError
from workers.locomotion import command as cmd
from workers.locomotion.command import COMMAND_DIM, CommandState
from workers.locomotion.cycle import GaitCycle
from workers.locomotion.spec import env_config_from_dict
from workers.locomotion.stepping import StepFamily
from workers.locomotion.walk_env import WALK_OBS_DIM, WalkEnv, WalkEnvConfig, pd_targets, walk_obs_dim
from workers.observation import MOTION_DIM
from workers.training import load_tensors, verify_manifest


class WalkStatus(NamedTuple):
    """Per-worker state after a control step."""

    arrived: np.ndarray  # (N,) bool: stood still at the goal for settle_s
    goal_dist: np.ndarray  # (N,) planar distance to the goal [m]
    lateral: np.ndarray  # (N,) distance from the path [m]
    v_ref: np.ndarray  # (N,) reference speed [m/s]


@dataclass
class WalkSkill:
    """A trained walking policy with its normaliser, env config and gait cycle."""

    folder: Path
    layers: list[tuple[torch.Tensor, torch.Tensor]]  # actor (weight, bias); tanh between layers
    obs_mean: np.ndarray  # (walk_obs_dim(env_config),)
    obs_std: np.ndarray  # (walk_obs_dim(env_config),)
    env_config: WalkEnvConfig
    cycle: GaitCycle | StepFamily  # the reference: a gait cycle, or the planned step family
    training: dict[str, Any] = field(default_factory=dict)

    @staticmethod
    def load(folder: str | Path) -> WalkSkill:
        folder = Path(folder)
        if not folder.is_dir():
            raise ModelFileError(f"{folder}: no such model folder; train one with "
                                 "`site-abs train workers/skill_specs/walk.yaml --out {folder}`")
        family = (folder / "step_family.npz").exists()
        ref_file = "step_family.npz" if family else "gait_cycle.npz"
        verify_manifest(folder, ["policy.safetensors", "obs_norm.safetensors", "training.json", ref_file])
        cycle: GaitCycle | StepFamily
        try:
            training = json.loads((folder / "training.json").read_text())
            env_config = env_config_from_dict(training["env"])
            if family:
                cycle = StepFamily.load(folder / ref_file)
            else:
                with np.load(folder / ref_file, allow_pickle=False) as z:
                    cycle = GaitCycle(z["coeffs"], float(z["period_s"]), float(z["speed_mps"]),
                                      z["stand"] if "stand" in z.files else None)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ModelFileError(f"{folder}: training.json or {ref_file} unreadable ({type(exc).__name__}: "
                                 f"{exc}); re-train the walk or restore the folder") from exc
        if (env_config.command.reference == "planned_family") != family:
            raise ModelFileError(f"{folder}: training.json's command.reference is {env_config.command.reference!r} "
                                 f"but the folder holds {ref_file}; re-train the walk or restore the folder")
        layers, mean, std = WalkSkill.load_actor(folder, walk_obs_dim(env_config))
        return WalkSkill(folder, layers, mean, std, env_config, cycle, training)

    @staticmethod
    def load_actor(folder: Path, obs_dim: int = WALK_OBS_DIM
                   ) -> tuple[list[tuple[torch.Tensor, torch.Tensor]], np.ndarray, np.ndarray]:
        """The actor's (weight, bias) layers and the observation normaliser's mean and std from ``folder``'s
        ``policy.safetensors`` and ``obs_norm.safetensors`` (a model folder or a training checkpoint);
        ``obs_dim``: the observation length of its env config (:func:`walk_obs_dim`)."""
        state = load_tensors(folder / "policy.safetensors")
        names = sorted(k for k in state if k.startswith("mlp_extractor.policy_net.") and k.endswith(".weight"))
        layers = [(state[k], state[k[:-6] + "bias"]) for k in names]
        layers.append((state["action_net.weight"], state["action_net.bias"]))
        if layers[0][0].shape[1] != obs_dim or layers[-1][0].shape[0] != NUM_JOINTS:
            raise ModelFileError(f"{folder / 'policy.safetensors'}: not a walking policy ({obs_dim} inputs, "
                                 f"{NUM_JOINTS} outputs expected)")
        norm = load_tensors(folder / "obs_norm.safetensors")
        mean = norm["mean"].double().numpy()
        std = np.sqrt(norm["var"].double().numpy() + 1e-8)
        return layers, mean, std

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions (B, 28) for raw observations (B, walk_obs_dim(env_config))."""
        x = torch.as_tensor(np.clip((np.atleast_2d(obs) - self.obs_mean) / self.obs_std, -10, 10), dtype=torch.float32)
        for k, (w, b) in enumerate(self.layers):
            x = torch.nn.functional.linear(x, w, b)
            if k + 1 < len(self.layers):
                x = torch.tanh(x)
        return np.clip(x.numpy().astype(np.float64), -1.0, 1.0)

    def make_env(self, **overrides: Any) -> WalkEnv:
        """A WalkEnv with this skill's configuration: no mid-walk starts and no root assistance (training's
        curriculum only) unless overridden."""
        import dataclasses

        from workers.locomotion.assist import AssistConfig

        cfg = dataclasses.replace(self.env_config, **{"rsi_prob": 0.0, "assist": AssistConfig(), **overrides})
        return WalkEnv(cfg, self.cycle)

    def controller(self, n: int) -> WalkController:
        """A batched controller for ``n`` workers."""
        return WalkController(self, n)


class WalkController:
    """Command state and PD targets for N walking workers (see the module docstring)."""

    def __init__(self, skill: WalkSkill, n: int) -> None:
        self.skill = skill
        self.n = n
        self.states: list[CommandState | None] = [None] * n
        self._still = np.zeros(n)
        self._ranges = joint_ranges()
        self._refs = np.zeros((n, NUM_JOINTS))  # each worker's reference joints of the current step

    def start(self, i: int, path_xy: np.ndarray) -> None:
        """Worker ``i`` walks ``path_xy`` (K, 2) [m]; the first vertex is where it stands now."""
        self.states[i] = CommandState.start(np.asarray(path_xy, dtype=np.float64))
        self._still[i] = 0.0

    def stop(self, i: int) -> None:
        """Worker ``i`` no longer walks."""
        self.states[i] = None

    @property
    def active(self) -> np.ndarray:
        return np.array([s is not None for s in self.states])

    def observations(self, motion: np.ndarray, root_xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """Policy observations (N, walk_obs_dim) after advancing every active worker's command state (the
        reference block, with ``observe_reference``, is the reference of this step, as in the env)."""
        c = self.skill.env_config
        family = self.skill.cycle if isinstance(self.skill.cycle, StepFamily) else None
        obs = np.zeros((self.n, walk_obs_dim(c)), dtype=np.float32)
        obs[:, COMMAND_DIM:WALK_OBS_DIM] = motion[:, :MOTION_DIM]
        for i, st in enumerate(self.states):
            if st is None:
                continue
            cmd.advance(st, root_xy[i], float(yaw[i]), c.control_dt, c.command, family)
            obs[i, :COMMAND_DIM] = cmd.features(st, root_xy[i], float(yaw[i]), c.command)
            self._refs[i] = cmd.reference_joints(st, c.command, self.skill.cycle)  # what this step's residual corrects
            if c.observe_reference:
                obs[i, WALK_OBS_DIM:] = self._refs[i]
        return obs

    def step(self, motion: np.ndarray, root_xy: np.ndarray, yaw: np.ndarray,
             root_vel_xy: np.ndarray | None = None) -> tuple[np.ndarray, WalkStatus]:
        """PD targets (N, 28) [rad] and status for one control step; ``motion`` (N, MOTION_DIM) is the
        shared motion features of each worker *now* (after the last physics step)."""
        c = self.skill.env_config
        obs = self.observations(motion, root_xy, yaw)
        act = self.skill.act(obs)
        targets = np.zeros((self.n, NUM_JOINTS))
        arrived = np.zeros(self.n, dtype=bool)
        goal = np.full(self.n, math.nan)
        lat = np.full(self.n, math.nan)
        vref = np.zeros(self.n)
        if root_vel_xy is None:  # the motion features carry the root velocity in the heading frame
            root_vel_xy = motion[:, 7:9]
        for i, st in enumerate(self.states):
            if st is None:
                continue
            targets[i] = pd_targets(act[i], self._refs[i], c, self._ranges)
            goal[i] = float(np.hypot(*(st.goal - root_xy[i])))
            speed = float(np.hypot(*root_vel_xy[i]))
            near = st.s > st.length - c.reward.goal_m - 0.3 and goal[i] < c.reward.goal_m
            self._still[i] = self._still[i] + c.control_dt if (near and speed < c.still_mps) else 0.0
            arrived[i] = self._still[i] >= c.settle_s - 1e-9
            lat[i], vref[i] = st.lateral, st.v_ref
        return targets, WalkStatus(arrived, goal, lat, vref)
