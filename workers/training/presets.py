"""Training presets: ``paper`` = Table 2 of the rebar-tying paper; ``fast`` = tuned for 2 CPU cores."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from workers.errors import ConfigError
from workers.training.bc import BCConfig
from workers.training.discriminator import DiscriminatorConfig


@dataclass(frozen=True)
class PPOConfig:
    """stable-baselines3 PPO hyper-parameters."""

    n_envs: int = 2  # parallel envs (DummyVecEnv: measured faster than SubprocVecEnv on 2 cores)
    n_steps: int = 1024  # steps per env per rollout (buffer = n_envs · n_steps)
    batch_size: int = 2048  # minibatch size
    n_epochs: int = 3  # epochs per update
    learning_rate: float = 3e-4  # Adam learning rate
    gamma: float = 0.99  # discount factor
    gae_lambda: float = 0.95  # GAE λ
    clip_range: float = 0.2  # PPO clip ε
    ent_coef: float = 0.0  # entropy bonus β
    vf_coef: float = 0.5  # value-loss weight
    max_grad_norm: float = 0.5  # gradient clipping
    net_arch: tuple[int, ...] = (256, 256)  # policy and value MLP widths
    log_std_init: float = -1.5  # initial log-std of the Gaussian policy
    target_kl: float | None = None  # early stop of the update when KL exceeds this


@dataclass(frozen=True)
class Preset:
    """Everything that defines how a skill trains, apart from the skill itself."""

    name: str
    method: str  # "gail" | "bc" | "bc_gail"
    ppo: PPOConfig = field(default_factory=PPOConfig)
    disc: DiscriminatorConfig = field(default_factory=DiscriminatorConfig)
    bc: BCConfig = field(default_factory=BCConfig)
    rsi_prob: float = 0.5  # reference-state initialisation probability
    checkpoint_every: int = 50_000  # samples between checkpoints
    torch_threads: int = 1  # torch intra-op threads while rollouts are collected (batch = n_envs rows)
    # torch intra-op threads for the PPO and discriminator updates (minibatches of batch_size rows), when the
    # envs are idle: the same bits as one thread (tests/test_batched_vec.py), faster where a core is free.
    update_threads: int = 1
    # "dummy" (SB3 DummyVecEnv), "threaded" (workers.training.threaded_vec), "batched"
    # (workers.training.batched_vec: all envs in one native call, GIL released; SkillEnv only) or "process"
    # (workers.training.process_vec: forked processes, for envs whose step is mostly Python): the same
    # rollouts bit for bit. Measured in benchmarks/bench_train.py (README section (g)).
    vec_env: str = "dummy"
    vec_threads: int = 2  # threads (processes with "process") that step the envs; with "threaded"/"batched" the calling thread counts
    obs_norm_update: bool = True  # keep updating the observation normaliser from rollouts (False: frozen at the demos')

    def __post_init__(self) -> None:
        if self.vec_env not in ("dummy", "threaded", "batched", "process"):
            raise ConfigError(f"preset {self.name!r}: vec_env {self.vec_env!r} is not one of 'dummy', 'threaded', "
                              "'batched', 'process'")
        for name in ("vec_threads", "torch_threads", "update_threads"):
            if getattr(self, name) < 1:
                raise ConfigError(f"preset {self.name!r}: {name} must be >= 1, got {getattr(self, name)}")


# Table 2 of the rebar-tying paper: PPO 3 epochs, β 2e-4, ε 0.1, γ 0.995, lr 5e-5, batch 2048,
# buffer 40960, 3×512; discriminator 3 epochs, lr 1e-3, batch 2048, buffer 40960, 1024-512, SGD m 0.9;
# 10 parallel environments (10 × 4096 = 40960).
PAPER = Preset(
    name="paper",
    method="gail",
    ppo=PPOConfig(
        n_envs=10, n_steps=4096, batch_size=2048, n_epochs=3, learning_rate=5e-5, gamma=0.995,
        clip_range=0.1, ent_coef=2e-4, net_arch=(512, 512, 512), log_std_init=0.0,
    ),
    disc=DiscriminatorConfig(
        hidden=(1024, 512), lr=1e-3, optimizer="sgd", momentum=0.9, epochs=3, batch_size=2048,
        reward_form="prob",
    ),
    vec_env="batched",
    vec_threads=2,
    update_threads=2,
)

# Tuned for two CPU cores (see models/rebar_tie/card.md for the measured learning curves).
FAST = Preset(
    name="fast",
    method="gail",
    ppo=PPOConfig(
        n_envs=2, n_steps=2048, batch_size=1024, n_epochs=3, learning_rate=3e-4, gamma=0.98,
        clip_range=0.2, ent_coef=0.0, net_arch=(256, 256), log_std_init=-2.0,
    ),
    disc=DiscriminatorConfig(
        hidden=(256, 256), lr=3e-4, optimizer="adam", epochs=2, batch_size=1024, grad_penalty=1.0,
        reward_form="prob", replay_size=100_000, replay_fraction=0.5, logit_reg=0.01,
    ),
    bc=BCConfig(epochs=20, batch_size=512, lr=1e-3, log_std=-2.0),
    checkpoint_every=40_960,
    # All envs in one native call on both cores, two torch threads in the updates: the same weights as
    # DummyVecEnv with one thread (tests/test_batched_vec.py), 1.3-1.55x its samples/s with 8-32 envs on the
    # idle 2-core machine (benchmarks/bench_train.py, README section (g)).
    vec_env="batched",
    vec_threads=2,
    update_threads=2,
)

# The robot arm (workers/arm/training.py; measured in models/arm_pick_place/card.md). SB3-style PPO
# (γ 0.99, λ 0.95, clip 0.2, 256×256) with a longer rollout than ``fast``: arm episodes run up to 500
# steps, so 4 envs × 2048 steps hold ~16 whole episodes per update and the success credit at the end of
# an episode reaches the advantages of its early steps; 5 epochs of 1024 keep the update cheap on two
# cores. lr 3e-5 and target_kl 0.01: BC→GAIL probes (49k samples, frozen normaliser) kept 25 % of the
# cloned policy's ~97 % pick-and-place with these and 0 % with lr 1e-4 / target_kl 0.03. The
# discriminator on (s, a) rows is ``fast``'s; R^I = D (bounded, as the absorbing-success credit needs).
# BC: the arm baseline's schedule.
ARM = Preset(
    name="arm",
    method="gail",
    ppo=PPOConfig(
        n_envs=4, n_steps=2048, batch_size=1024, n_epochs=5, learning_rate=3e-5, gamma=0.99, gae_lambda=0.95,
        clip_range=0.2, ent_coef=0.0, net_arch=(256, 256), log_std_init=-1.0, target_kl=0.01,
    ),
    disc=DiscriminatorConfig(
        hidden=(256, 256), lr=3e-4, optimizer="adam", epochs=2, batch_size=1024, grad_penalty=1.0,
        reward_form="prob", replay_size=100_000, replay_fraction=0.5, logit_reg=0.01,
    ),
    bc=BCConfig(epochs=40, batch_size=512, lr=1e-3, log_std=-2.0),
    rsi_prob=0.0,
    checkpoint_every=65_536,
    # Frozen at the demonstrations' statistics: measured, a normaliser that follows the rollouts drifts
    # (ee_x std ×5.7 after 49k samples) and alone takes the cloned policy from 97 % to 0 % pick-and-place.
    obs_norm_update=False,
)

# ``fast`` with more envs and the same 4096 samples per rollout (4 x 1024, 8 x 512): the policy's forward
# pass, the discriminator reward and SB3's per-step bookkeeping are batched over the envs, so they cost
# less per sample. bench_train.py (GAIL, idle machine): 1,235 samples/s with 2 envs, 1,462-1,610 with 4,
# 1,932 with 8 (16 envs would cut each env's rollout to 256 steps, about 1.5 episodes).
FAST4 = replace(FAST, name="fast4", ppo=replace(FAST.ppo, n_envs=4, n_steps=1024))
FAST8 = replace(FAST, name="fast8", ppo=replace(FAST.ppo, n_envs=8, n_steps=512))

# The learned walk (workers/locomotion, models/walk/card.md): ``fast8`` with a smaller, safer PPO step.
# Measured on the walk: lr 3e-4 / 3 epochs of 1024 gave approx-KL 0.09-0.13 and clip fraction 0.5 per
# update (the policy thrashed, episodes did not lengthen in 200k samples); lr 1e-4 with 5 epochs of 512
# and target_kl 0.03 keeps KL ~0.027, clip fraction ~0.21. Wider exploration (log-std -1.2) for balance.
WALK = replace(FAST8, name="walk", ppo=replace(FAST8.ppo, n_epochs=5, batch_size=512, learning_rate=1e-4,
                                                 log_std_init=-1.2, target_kl=0.03), checkpoint_every=200_000,
               # The walk env's step is mostly Python: its envs step in two processes (this one and a forked
               # worker), two torch threads in the updates; the same rollouts bit for bit as DummyVecEnv, 1.69x its
               # samples/s (benchmarks/bench_train.py --spec workers/skill_specs/walk.yaml --preset walk, section (g)).
               vec_env="process", vec_threads=2, update_threads=2)

# The walk with a quieter start (session 13): with the walk preset's log-std -1.2 the zero-mean residual's
# noise topples the planned steps within ~1 s where the reference alone stands ~5.7 s (models/walk/NOTES.md);
# -2.0 (the tying presets') keeps more of the reference's own balance while PPO starts.
WALK_QUIET = replace(WALK, name="walk_quiet", ppo=replace(WALK.ppo, log_std_init=-2.0))

PRESETS: dict[str, Preset] = {p.name: p for p in (PAPER, FAST, FAST4, FAST8, ARM, WALK, WALK_QUIET)}


def get_preset(name: str, method: str | None = None) -> Preset:
    """The named preset, optionally with another method ('bc', 'gail', 'bc_gail')."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; valid presets: {sorted(PRESETS)}")
    preset = PRESETS[name]
    if method is not None:
        if method not in ("bc", "gail", "bc_gail"):
            raise ConfigError(f"unknown method {method!r}; valid: 'bc', 'gail', 'bc_gail'")
        preset = replace(preset, method=method)
    return preset
