"""Behaviour cloning: fit a stable-baselines3 policy's mean action to demonstration (obs, action) pairs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy


@dataclass(frozen=True)
class BCConfig:
    """Supervised warm start of the policy's mean action."""

    epochs: int = 30  # passes over the demonstration pairs
    batch_size: int = 512  # minibatch size
    lr: float = 1e-3  # Adam learning rate
    log_std: float = -1.5  # policy log-std set after cloning (exploration around the cloned mean)


def behaviour_clone(
    policy: ActorCriticPolicy,
    obs: np.ndarray,
    actions: np.ndarray,
    cfg: BCConfig,
    rng: np.random.Generator,
) -> list[float]:
    """Minimise ‖μ(obs) − action‖² over the policy's actor; returns the mean loss per epoch.

    ``obs`` (N, obs_dim) must already be normalised the way the policy sees observations;
    ``actions`` (N, act_dim) in the policy's action space.
    """
    x = torch.as_tensor(obs, dtype=torch.float32)
    y = torch.as_tensor(np.clip(actions, -1.0, 1.0), dtype=torch.float32)
    params = [p for n, p in policy.named_parameters() if not n.startswith(("value_net", "mlp_extractor.value"))]
    opt = torch.optim.Adam(params, lr=cfg.lr)
    losses: list[float] = []
    n = x.shape[0]
    policy.set_training_mode(True)
    for _ in range(cfg.epochs):
        order = torch.as_tensor(rng.permutation(n))
        total, count = 0.0, 0
        for start in range(0, n, cfg.batch_size):
            b = order[start : start + cfg.batch_size]
            mean = policy.get_distribution(x[b]).mode()  # the diagonal Gaussian's mean (keeps the graph)
            loss = torch.mean((mean - y[b]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(b)
            count += len(b)
        losses.append(total / count)
    policy.set_training_mode(False)
    if hasattr(policy, "log_std"):
        with torch.no_grad():
            policy.log_std.fill_(cfg.log_std)
    return losses
