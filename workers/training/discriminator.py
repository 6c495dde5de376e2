"""State-transition discriminator D(s_n, s_{n+1}) on motion features (rebar-tying paper, Eq. 6-8).

D is trained to maximise E_demo[log D] + E_policy[log(1 − D)] (Eq. 7), i.e. binary cross-entropy with
demonstration transitions labelled 1 and policy transitions 0, optionally with a gradient penalty on the
demonstration inputs (AMP). The imitation reward is R^I = D (Eq. 8, the ``paper`` form) or −log(1 − D)
(the ``gail`` form), clipped to a finite range.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
from torch import nn

RewardForm = Literal["prob", "neg_log_one_minus"]


@dataclass(frozen=True)
class DiscriminatorConfig:
    """Discriminator network and its optimiser (Table 2 of the rebar-tying paper for ``paper``)."""

    hidden: tuple[int, ...] = (1024, 512)  # hidden layer widths
    lr: float = 1e-3  # learning rate
    optimizer: Literal["sgd", "adam"] = "sgd"  # SGD with momentum (paper) or Adam
    momentum: float = 0.9  # SGD momentum
    epochs: int = 3  # passes over each rollout's transitions per update
    batch_size: int = 2048  # minibatch size (policy samples; as many demo samples are drawn)
    grad_penalty: float = 0.0  # weight of the gradient penalty on demo inputs (0 disables)
    reward_form: RewardForm = "prob"  # R^I = D ("prob", paper) or −log(1 − D)
    replay_size: int = 0  # past policy transitions kept for training (0 disables the replay buffer)
    replay_fraction: float = 0.5  # share of policy samples drawn from the replay buffer
    weight_decay: float = 0.0  # L2 on the weights
    logit_reg: float = 0.0  # L2 on the last layer's weights (AMP's logit regularisation)


class Discriminator(nn.Module):
    """MLP on one input row → logit of 'from demonstrations'.

    For the humanoid a row is a state transition [x(s_n), x(s_{n+1})] (state-only, the rebar-tying
    paper); for the arm it is a state-action pair [s, a] (classic GAIL, the arm paper).
    """

    mean: torch.Tensor  # feature means, buffer of shape (input_dim,)
    std: torch.Tensor  # feature standard deviations (>= 1e-3), buffer of shape (input_dim,)

    def __init__(self, input_dim: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = input_dim
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(width, 1)
        self.input_dim = input_dim
        # Feature standardisation (set from demonstrations; buffers so they travel with state_dict).
        self.register_buffer("mean", torch.zeros(input_dim))
        self.register_buffer("std", torch.ones(input_dim))

    def set_normaliser(self, mean: np.ndarray, std: np.ndarray) -> None:
        self.mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.std.copy_(torch.as_tensor(np.maximum(std, 1e-3), dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits, shape (B,), for rows ``x`` of shape (B, input_dim)."""
        return self.head(self.body((x - self.mean) / self.std)).squeeze(-1)


def discriminator_loss(logits_demo: torch.Tensor, logits_policy: torch.Tensor) -> torch.Tensor:
    """Negative GAN objective of Eq. 7 (to minimise): −E_M[log D] − E_π[log(1 − D)]."""
    bce = nn.functional.binary_cross_entropy_with_logits
    return bce(logits_demo, torch.ones_like(logits_demo)) + bce(logits_policy, torch.zeros_like(logits_policy))


def gradient_penalty(disc: Discriminator, x_demo: torch.Tensor) -> torch.Tensor:
    """E_M[‖∇_x logit(x)‖²] on demonstration inputs (zero for a constant discriminator)."""
    x = x_demo.detach().clone().requires_grad_(True)
    logits = disc(x)
    (grad,) = torch.autograd.grad(logits.sum(), x, create_graph=True)
    return grad.pow(2).sum(dim=-1).mean()


def imitation_reward(logits: torch.Tensor, form: RewardForm, max_reward: float = 10.0) -> torch.Tensor:
    """R^I from logits: D (paper, Eq. 8) or −log(1 − D); monotone increasing in D."""
    if form == "prob":
        return torch.sigmoid(logits)
    if form == "neg_log_one_minus":
        # −log(1 − σ(z)) = softplus(z), numerically stable.
        return nn.functional.softplus(logits).clamp(max=max_reward)
    raise ValueError(f"unknown reward form {form!r}; valid: 'prob', 'neg_log_one_minus'")


class TransitionReplay:
    """FIFO ring buffer of past policy transitions (float32 rows)."""

    def __init__(self, capacity: int, width: int) -> None:
        self.capacity = capacity
        self.data = np.zeros((capacity, width), dtype=np.float32)
        self.size = 0
        self._next = 0

    def add(self, rows: np.ndarray) -> None:
        rows = rows[-self.capacity :]
        n = rows.shape[0]
        end = self._next + n
        if end <= self.capacity:
            self.data[self._next : end] = rows
        else:
            first = self.capacity - self._next
            self.data[self._next :] = rows[:first]
            self.data[: n - first] = rows[first:]
        self._next = end % self.capacity
        self.size = min(self.capacity, self.size + n)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.data[rng.integers(0, self.size, size=n)]


class DiscriminatorTrainer:
    """Owns a discriminator, its optimiser and replay buffer; updates it from rollouts."""

    def __init__(
        self, demo_transitions: np.ndarray, cfg: DiscriminatorConfig, rng: np.random.Generator
    ) -> None:
        if demo_transitions.ndim != 2 or demo_transitions.shape[0] == 0:
            raise ValueError(f"demonstration rows must be a non-empty (N, D) array, got {demo_transitions.shape}")
        self.cfg = cfg
        self.rng = rng
        self.demo = demo_transitions.astype(np.float32)
        self.disc = Discriminator(self.demo.shape[1], cfg.hidden)
        self.disc.set_normaliser(self.demo.mean(axis=0), self.demo.std(axis=0))
        params = self.disc.parameters()
        if cfg.optimizer == "sgd":
            self.opt: torch.optim.Optimizer = torch.optim.SGD(
                params, lr=cfg.lr, momentum=cfg.momentum, weight_decay=cfg.weight_decay
            )
        else:
            self.opt = torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
        self.replay = TransitionReplay(cfg.replay_size, self.demo.shape[1]) if cfg.replay_size > 0 else None

    @torch.no_grad()
    def reward(self, transitions: np.ndarray) -> np.ndarray:
        """R^I for policy transitions (N, 2F), float64 (N,)."""
        return self.reward_and_prob(transitions)[0]

    @torch.no_grad()
    def reward_and_prob(self, transitions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """R^I and D for policy transitions (N, 2F) from one forward pass."""
        logits = self.disc(torch.as_tensor(transitions, dtype=torch.float32))
        reward = imitation_reward(logits, self.cfg.reward_form).double().numpy()
        return reward, torch.sigmoid(logits).numpy()

    @torch.no_grad()
    def prob(self, transitions: np.ndarray) -> np.ndarray:
        return torch.sigmoid(self.disc(torch.as_tensor(transitions, dtype=torch.float32))).numpy()

    def update(self, policy_transitions: np.ndarray) -> dict[str, float]:
        """Train on one rollout's transitions (plus replay); returns mean loss and accuracies."""
        cfg = self.cfg
        fresh = policy_transitions.astype(np.float32)
        n = fresh.shape[0]
        bs = min(cfg.batch_size, n)
        stats = {"disc_loss": 0.0, "disc_acc_demo": 0.0, "disc_acc_policy": 0.0, "disc_grad_penalty": 0.0}
        steps = 0
        for _ in range(cfg.epochs):
            order = self.rng.permutation(n)
            for start in range(0, n - bs + 1, bs):
                pol = fresh[order[start : start + bs]]
                if self.replay is not None and self.replay.size > 0:
                    k = int(bs * cfg.replay_fraction)
                    pol = np.concatenate([pol[: bs - k], self.replay.sample(k, self.rng)])
                demo = self.demo[self.rng.integers(0, self.demo.shape[0], size=bs)]
                x_d = torch.as_tensor(demo)
                x_p = torch.as_tensor(pol)
                ld, lp = self.disc(x_d), self.disc(x_p)
                loss = discriminator_loss(ld, lp)
                gp = gradient_penalty(self.disc, x_d) if cfg.grad_penalty > 0 else torch.zeros(())
                total = loss + cfg.grad_penalty * gp
                if cfg.logit_reg > 0:
                    total = total + cfg.logit_reg * self.disc.head.weight.pow(2).sum()
                self.opt.zero_grad()
                total.backward()
                self.opt.step()
                stats["disc_loss"] += float(loss.detach())
                stats["disc_acc_demo"] += float((ld > 0).float().mean())
                stats["disc_acc_policy"] += float((lp < 0).float().mean())
                stats["disc_grad_penalty"] += float(gp.detach())
                steps += 1
        if self.replay is not None:
            self.replay.add(fresh)
        return {k: v / max(steps, 1) for k, v in stats.items()}
