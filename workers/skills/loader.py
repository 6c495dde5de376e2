"""Load a trained skill from its model folder for inference (weights-only, checksummed)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import FlattenExtractor

from workers.body import NUM_JOINTS
from workers.errors import ModelFileError
from workers.height_sampling import HeightSamplingConfig
from workers.manifest import read_listed
from workers.motion import ReferenceLibrary, load_clip
from workers.observation import OBS_DIM
from workers.safe_read import parse_json
from workers.skill_env import SkillEnv, SkillEnvConfig
from workers.tasks import TaskRewardConfig
from workers.tie_points import TiePointsConfig
from workers.training import load_tensors, verify_manifest


def env_config_from_dict(d: dict[str, Any]) -> SkillEnvConfig:
    d = dict(d)
    reward = TaskRewardConfig(**d.pop("reward"))
    for k in ("height_range", "area_half_size"):
        d[k] = tuple(d[k])
    raw: dict[str, Any] | None = d.pop("ties", None)  # absent in models trained before tie mode
    kw: dict[str, Any] = {} if raw is None else {k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()}
    ties = None if raw is None else TiePointsConfig(**kw)
    sampling = HeightSamplingConfig(**d.pop("height_sampling", {}))  # absent before session 11: uniform
    return SkillEnvConfig(reward=reward, ties=ties, height_sampling=sampling, **d)


def build_policy(net_arch: list[int], log_std_init: float) -> ActorCriticPolicy:
    obs_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
    act_space = gym.spaces.Box(-1.0, 1.0, shape=(NUM_JOINTS,), dtype=np.float32)
    return ActorCriticPolicy(obs_space, act_space, lambda _: 0.0,
                             net_arch={"pi": net_arch, "vf": net_arch}, log_std_init=log_std_init)


def load_weights(folder: Path, policy: ActorCriticPolicy) -> tuple[np.ndarray, np.ndarray]:
    """Load ``folder/policy.safetensors`` into ``policy`` (inference mode) and return the observation
    normaliser's mean and standard deviation from ``folder/obs_norm.safetensors``."""
    try:
        policy.load_state_dict(load_tensors(folder / "policy.safetensors"))
    except RuntimeError as exc:
        raise ModelFileError(f"{folder / 'policy.safetensors'}: does not match the network in training.json ({exc})") from exc
    policy.set_training_mode(False)
    norm = load_tensors(folder / "obs_norm.safetensors")
    try:
        mean = norm["mean"].double().numpy()
        std = np.sqrt(norm["var"].double().numpy() + 1e-8)
    except KeyError as exc:
        raise ModelFileError(f"{folder / 'obs_norm.safetensors'}: no tensor {exc}; expected 'mean' and 'var'") from exc
    if mean.shape != (OBS_DIM,) or std.shape != (OBS_DIM,) or not np.all(np.isfinite(mean) & np.isfinite(std)):
        raise ModelFileError(f"{folder / 'obs_norm.safetensors'}: expected finite 'mean' and 'var' of shape "
                             f"({OBS_DIM},), got {tuple(mean.shape)} and {tuple(std.shape)}")
    return mean, std


@dataclass
class Skill:
    """A trained skill: policy, observation normaliser, kinematic reference, env config."""

    folder: Path
    policy: ActorCriticPolicy
    obs_mean: np.ndarray
    obs_std: np.ndarray
    env_config: SkillEnvConfig
    library: ReferenceLibrary
    training: dict[str, Any]
    _layers: list[tuple[torch.Tensor, torch.Tensor | None, bool]] | None = field(default=None, init=False, repr=False)

    @staticmethod
    def load(folder: str | Path) -> Skill:
        folder = Path(folder)
        if not folder.is_dir():
            raise ModelFileError(f"{folder}: no such model folder; train one with `site-abs train`")
        refs = sorted((folder / "reference").glob("*.npz"))
        # Every file loaded below must be listed (and match) in the manifest: nothing unchecked gets in.
        manifest = verify_manifest(folder, ["policy.safetensors", "obs_norm.safetensors", "training.json",
                                            *(p.relative_to(folder).as_posix() for p in refs)])
        # Read once, checked against the manifest, depth-limited (a 100,000-deep list is an error, not a crash).
        training = parse_json(read_listed(folder, "training.json", manifest).decode("utf-8", "replace"),
                              str(folder / "training.json"), error=ModelFileError)
        try:
            ppo = training["preset"]["ppo"]
            policy = build_policy(list(ppo["net_arch"]), float(ppo["log_std_init"]))
            env_config = env_config_from_dict(training["env"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise ModelFileError(f"{folder / 'training.json'}: unreadable or malformed ({type(exc).__name__}: "
                                 f"{exc}); re-train the skill or restore the folder") from exc
        mean, std = load_weights(folder, policy)
        clips = [load_clip(p) for p in refs]
        if not clips:
            raise ModelFileError(f"{folder / 'reference'}: no reference clips")
        return Skill(folder, policy, mean, std, env_config, ReferenceLibrary(clips), training)

    @property
    def name(self) -> str:
        return str(self.training.get("skill", self.folder.name))

    def normalise(self, obs: np.ndarray) -> np.ndarray:
        return np.clip((obs - self.obs_mean) / self.obs_std, -10.0, 10.0).astype(np.float32)

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions for a batch of raw observations (B, OBS_DIM) → (B, 28)."""
        x = torch.as_tensor(self.normalise(np.atleast_2d(obs)))
        layers = self.actor_layers()
        if layers:
            # The diagonal Gaussian's mode is its mean, the action net's output: the same torch operations
            # as get_distribution(x).mode(), without nn.Module dispatch and a torch Normal every step.
            mean = x
            for w, b, tanh in layers:
                mean = torch.nn.functional.linear(mean, w, b)
                if tanh:
                    mean = torch.tanh(mean)
        else:  # pragma: no cover - another network shape: SB3's own path
            mean = self.policy.get_distribution(x).mode()
        return np.clip(mean.numpy(), -1.0, 1.0)

    def actor_layers(self) -> list[tuple[torch.Tensor, torch.Tensor | None, bool]]:
        """(weight, bias, tanh after) of the actor, input to mean action; [] unless the policy is the
        Flatten -> (Linear, Tanh)* -> Linear -> diagonal Gaussian that ``build_policy`` makes."""
        if self._layers is None:
            p = self.policy
            mods = [*p.mlp_extractor.policy_net, p.action_net]
            ok = (isinstance(p.action_dist, DiagGaussianDistribution)
                  and isinstance(p.pi_features_extractor, FlattenExtractor)
                  and all(isinstance(m, torch.nn.Linear | torch.nn.Tanh) for m in mods)
                  and isinstance(mods[-1], torch.nn.Linear))
            layers: list[tuple[torch.Tensor, torch.Tensor | None, bool]] = []
            for k, m in enumerate(mods if ok else []):
                if isinstance(m, torch.nn.Linear):
                    layers.append((m.weight, m.bias, k + 1 < len(mods) and isinstance(mods[k + 1], torch.nn.Tanh)))
            self._layers = layers
        return self._layers

    def make_env(self, **overrides: Any) -> SkillEnv:
        import dataclasses

        return SkillEnv(self.library, dataclasses.replace(self.env_config, **overrides))
