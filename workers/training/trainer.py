"""Train a skill from its spec: BC, GAIL or BC→GAIL on stable-baselines3 PPO, with checkpoints."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from workers.errors import ConfigError, ModelFileError
from workers.training.adapter import TrainingAdapter
from workers.training.bc import behaviour_clone
from workers.training.checkpoint import (
    CheckpointDir,
    load_tensors,
    load_torch_state,
    save_torch_state,
    save_weights,
    write_json,
)
from workers.training.discriminator import DiscriminatorTrainer
from workers.training.gail import DiscriminatorUpdateCallback, EpisodeStatsCallback, GAILRewardWrapper
from workers.training.model_folder import save_model_folder
from workers.training.selection import (
    SelectionConfig,
    choose,
    clear_candidates,
    list_candidates,
    save_candidate,
    score_results,
    summary,
)
from workers.training.session import TrainRequest, TrainSession
from workers.training.threaded_vec import make_vec_env


def _obs_rms(venv: VecNormalize) -> RunningMeanStd:
    """The normaliser's statistics: SB3 types ``obs_rms`` as its dict-observation form, ours are a Box."""
    return cast(RunningMeanStd, venv.obs_rms)


def _build(req: TrainRequest, adapter: TrainingAdapter | None = None) -> TrainSession:
    torch.set_num_threads(req.preset.torch_threads)
    # The discriminator's initial weights come from torch's global generator, which PPO seeds only later:
    # seed it here, so one command and seed give one set of weights on one machine.
    torch.manual_seed(req.seed)
    rng = np.random.default_rng(req.seed)
    preset = req.preset
    if adapter is None:  # train() builds and checks its adapter before anything is written
        adapter = req.spec.make_adapter()
        _check_vec_env(req, adapter)
    base: VecEnv = make_vec_env(adapter.env_fns(preset, req.seed), preset.vec_env, preset.vec_threads)
    disc = wrapper = None
    if preset.method in ("gail", "bc_gail"):
        disc = DiscriminatorTrainer(adapter.disc_rows(), preset.disc, rng)
        wrapper = GAILRewardWrapper(base, disc, adapter.w_imitation, adapter.feature_slice, adapter.pairing)
        base = wrapper
    venv = VecNormalize(base, norm_obs=True, norm_reward=False, clip_obs=10.0, gamma=preset.ppo.gamma)
    bc = adapter.bc_data()
    # Observation standardisation starts from the demonstrations' statistics (and keeps updating).
    obs_rms = _obs_rms(venv)
    obs_rms.mean = bc.obs.mean(axis=0).astype(np.float64)
    obs_rms.var = np.maximum(bc.obs.var(axis=0), 1e-4).astype(np.float64)
    obs_rms.count = float(bc.obs.shape[0])
    venv.training = preset.obs_norm_update  # False: the normaliser stays at the demonstrations' statistics
    p = preset.ppo
    model = PPO(
        "MlpPolicy", venv, n_steps=p.n_steps, batch_size=p.batch_size, n_epochs=p.n_epochs,
        learning_rate=p.learning_rate, gamma=p.gamma, gae_lambda=p.gae_lambda, clip_range=p.clip_range,
        ent_coef=p.ent_coef, vf_coef=p.vf_coef, max_grad_norm=p.max_grad_norm, target_kl=p.target_kl,
        policy_kwargs={"net_arch": {"pi": list(p.net_arch), "vf": list(p.net_arch)}, "log_std_init": p.log_std_init},
        tensorboard_log=str(req.out / "tb"), seed=req.seed, device="cpu", verbose=0,
    )
    init = None
    if req.init_from is not None:  # before BC, so BC (if any) refines the warm policy
        from workers.training.finetune import warm_start

        resuming = req.resume and CheckpointDir(req.out).latest() is not None
        init = warm_start(model.policy, obs_rms, disc, req.init_from, load=not resuming).as_dict()
    history: list[dict[str, Any]] = []
    if preset.method in ("bc", "bc_gail"):
        t0 = time.time()
        obs = cast(np.ndarray, venv.normalize_obs(bc.obs))  # an array for array observations
        losses = behaviour_clone(model.policy, obs, bc.actions, preset.bc, rng)
        history.append({"samples": 0, "bc_loss_first": losses[0], "bc_loss_last": losses[-1],
                        "bc_pairs": int(bc.obs.shape[0]), "bc_wall_s": time.time() - t0})
    return TrainSession(model, venv, disc, wrapper, adapter, history, 0.0, init)


def _check_vec_env(req: TrainRequest, adapter: TrainingAdapter) -> None:
    shared = adapter.shared_state(req.preset) if req.preset.vec_env == "process" else None
    if shared is not None:
        raise ConfigError(f"{getattr(req.spec, 'source', 'the spec')}: vec_env 'process' steps the envs in separate "
                          f"processes, but they share {shared}; fix: use --vec-env threaded")


def _save_checkpoint(sess: TrainSession, ck: CheckpointDir) -> Path:
    tmp = ck.begin()
    save_weights(tmp, sess)
    save_torch_state(tmp / "policy_optim.pt", sess.model.policy.optimizer.state_dict())
    if sess.disc is not None:
        save_torch_state(tmp / "disc_optim.pt", sess.disc.opt.state_dict())
    state: dict[str, Any] = {"num_timesteps": int(sess.model.num_timesteps), "elapsed_s": sess.elapsed_s,
                             "history": sess.history}
    heights = getattr(sess.adapter, "heights", None)
    if heights is not None:  # the adaptive height sampler's bins, so a resumed run draws as this one would
        state["height_sampling"] = heights.summary()
    write_json(tmp / "state.json", state)
    return ck.commit(tmp, int(sess.model.num_timesteps))


def _load_weights(sess: TrainSession, path: Path) -> None:
    """Policy, observation normaliser and discriminator weights (what :func:`save_weights` writes)."""
    sess.model.policy.load_state_dict(load_tensors(path / "policy.safetensors"))
    norm = load_tensors(path / "obs_norm.safetensors")
    obs_rms = _obs_rms(sess.venv)
    obs_rms.mean = norm["mean"].double().numpy()
    obs_rms.var = norm["var"].double().numpy()
    obs_rms.count = float(norm["count"][0])
    if sess.disc is not None:
        sess.disc.disc.load_state_dict(load_tensors(path / "discriminator.safetensors"))


def _load_checkpoint(sess: TrainSession, path: Path) -> None:
    _load_weights(sess, path)
    sess.model.policy.optimizer.load_state_dict(load_torch_state(path / "policy_optim.pt"))
    if sess.disc is not None:
        sess.disc.opt.load_state_dict(load_torch_state(path / "disc_optim.pt"))
    import json

    state = json.loads((path / "state.json").read_text())
    sess.model.num_timesteps = int(state["num_timesteps"])
    sess.elapsed_s = float(state["elapsed_s"])
    sess.history = list(state["history"])
    heights = getattr(sess.adapter, "heights", None)
    if heights is not None and "height_sampling" in state:
        heights.restore(state["height_sampling"])


class ThreadPhaseCallback(BaseCallback):
    """torch's intra-op threads per phase: ``rollout`` threads while envs are stepped (batches of n_envs
    rows, where the envs' own threads want the cores), ``update`` threads for the discriminator and PPO
    updates that follow each rollout. Listed first, so it switches before the discriminator's update."""

    def __init__(self, rollout: int, update: int) -> None:
        super().__init__()
        self.rollout, self.update = rollout, update

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        torch.set_num_threads(self.rollout)

    def _on_rollout_end(self) -> None:
        torch.set_num_threads(self.update)


class _RunCallback(BaseCallback):
    """Progress bar, learning-curve rows, wall clock and periodic checkpoints (after D's update)."""

    def __init__(self, sess: TrainSession, stats: EpisodeStatsCallback, disc_cb: DiscriminatorUpdateCallback | None,
                 ck: CheckpointDir, every: int, total: int, progress: bool, root: Path,
                 select: SelectionConfig | None = None) -> None:
        super().__init__()
        self.sess, self.stats, self.disc_cb, self.ck, self.every, self.total = sess, stats, disc_cb, ck, every, total
        self.root, self.select = root, select
        self._last_ck = sess.model.num_timesteps
        if select is not None:  # a resumed run goes on from its last candidate
            kept = [step for step, _ in list_candidates(root)]
            self._next_cand = max(select.first_step(total), kept[-1] + select.every if kept else 0)
        self._t = time.time()
        self._bar = None
        if progress:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=sess.model.num_timesteps, unit="samples", file=sys.stderr,
                             dynamic_ncols=True, smoothing=0.1)

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        now = time.time()
        self.sess.elapsed_s += now - self._t
        self._t = now
        n = int(self.num_timesteps)
        row: dict[str, Any] = {"samples": n, "wall_s": round(self.sess.elapsed_s, 2)}
        if self.stats.history and self.stats.history[-1]["samples"] == n:
            row.update({k: v for k, v in self.stats.history[-1].items() if k != "samples"})
        if self.disc_cb is not None:
            row.update(self.disc_cb.last_stats)
        self.sess.history.append(row)
        if self._bar is not None:
            self._bar.n = min(n, self.total)
            self._bar.set_postfix({"succ": f"{row.get('success_rate', float('nan')):.2f}",
                                   "fall": f"{row.get('fall_rate', float('nan')):.2f}",
                                   "D": f"{row.get('disc_mean_d_policy', float('nan')):.2f}",
                                   "sps": f"{n / max(self.sess.elapsed_s, 1e-6):.0f}"})
            self._bar.refresh()
        if n - self._last_ck >= self.every:
            _save_checkpoint(self.sess, self.ck)
            self._last_ck = n
        if self.select is not None and n >= self._next_cand and n < self.total:  # the last one comes after learn()
            save_candidate(self.root, n, lambda d: save_weights(d, self.sess))
            self._next_cand = n + self.select.every

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


#: What a folder training may write into holds besides nothing: a model folder's files or its checkpoints.
_MODEL_MARKS = ("manifest.json", "training.json", "ckpt")


def check_model_out(out: Path) -> None:
    """Refuse a ``--out`` that training would write into or rotate checkpoints in but that is not a model
    folder: an existing file, or a non-empty folder holding none of :data:`_MODEL_MARKS` (a user's folder).
    Raised before anything is written (:class:`~workers.errors.OutputError`)."""
    from workers.errors import OutputError

    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise OutputError(f"{out}: --out must be a folder (it is {'a symlink' if out.is_symlink() else 'a file'}); "
                          "fix: choose a new --out, e.g. models/NAME")
    if not out.is_dir():
        return
    entries = sorted(p.name for p in out.iterdir())
    if entries and not any(m in entries for m in _MODEL_MARKS):
        shown = ", ".join(entries[:5]) + (f" and {len(entries) - 5} more" if len(entries) > 5 else "")
        raise OutputError(f"{out}: --out holds files that are not a site-abs model folder ({shown}); training writes "
                          "its weights and rotates checkpoints there, so it is refused and nothing was written; fix: "
                          "choose a new --out (e.g. models/NAME) or an empty folder")


def train(req: TrainRequest) -> Path:
    """Run training and write the model folder ``req.out``; returns it."""
    check_model_out(req.out)
    if getattr(req.spec, "selection", None) is not None and req.validator is None and req.preset.method != "bc":
        raise ConfigError(f"{getattr(req.spec, 'source', 'the spec')}: field 'selection' needs validation rollouts, "
                          "and this training request has no validator; fix: train with `site-abs train`, or pass "
                          "validator=workers.skills.validate_tie_candidate")
    adapter = req.spec.make_adapter()
    _check_vec_env(req, adapter)  # before anything is written
    req.out.mkdir(parents=True, exist_ok=True)
    sess = _build(req, adapter)
    ck = CheckpointDir(req.out)
    latest = ck.latest() if req.resume else None
    if latest is not None:
        try:
            _load_checkpoint(sess, latest)
        except (RuntimeError, KeyError, ValueError, TypeError, OSError) as exc:  # a ModelFileError passes as is
            raise ModelFileError(
                f"{latest}: cannot resume from this checkpoint ({type(exc).__name__}: {exc}); it was written with "
                "another spec, preset or method, or it is damaged; fix: resume with the same spec and options, "
                "or train into a new --out without --resume") from exc
        print(f"resumed from {latest} at {sess.model.num_timesteps} samples", file=sys.stderr)
    if req.preset.method != "bc":
        stats = EpisodeStatsCallback()
        disc_cb = DiscriminatorUpdateCallback(sess.wrapper) if sess.wrapper is not None else None
        select = getattr(req.spec, "selection", None)
        if select is not None and latest is None:  # a fresh run: no other run's candidates to choose from
            clear_candidates(req.out)
        run_cb = _RunCallback(sess, stats, disc_cb, ck, req.preset.checkpoint_every, req.steps, req.progress,
                              req.out, select)
        phases = ThreadPhaseCallback(req.preset.torch_threads, req.preset.update_threads)
        cbs: list[BaseCallback] = [c for c in (phases, disc_cb, stats, run_cb) if c is not None]
        remaining = req.steps - sess.model.num_timesteps
        try:
            if remaining > 0:
                sess.model.learn(total_timesteps=remaining, callback=CallbackList(cbs),
                                 reset_num_timesteps=latest is None, tb_log_name="ppo")
        finally:
            run_cb.close()
            torch.set_num_threads(req.preset.torch_threads)
        _save_checkpoint(sess, ck)
        if select is not None:
            save_candidate(req.out, int(sess.model.num_timesteps), lambda d: save_weights(d, sess))
            _select(req, sess, select)
    save_model_folder(req, sess)
    return req.out


def _select(req: TrainRequest, sess: TrainSession, cfg: SelectionConfig) -> None:
    """Score every candidate on the validation episodes and load the chosen one's weights into ``sess``
    (what the model folder then holds); the record goes to training.json's ``selection``."""
    cands = list_candidates(req.out)
    n_h = cfg.bins
    bar = None
    if req.progress:
        from tqdm import tqdm

        bar = tqdm(total=len(cands) * n_h * cfg.episodes, unit="episodes", file=sys.stderr, dynamic_ncols=True,
                   desc=f"selecting among {len(cands)} candidates")
    t0 = time.time()
    torch.set_num_threads(1)  # one episode's batch-1 forward: more threads only add overhead
    scores = []
    heights = np.zeros(0)
    try:
        for step, path in cands:
            assert req.validator is not None  # checked before training
            heights, success, fell = req.validator(sess.adapter, path, req.preset, cfg, bar.update if bar else None)
            scores.append(score_results(step, heights, success, fell))
            if bar is not None:
                bar.set_postfix({"step": step, "min": f"{scores[-1].min_success:.2f}",
                                 "mean": f"{scores[-1].mean_success:.3f}"})
    finally:
        if bar is not None:
            bar.close()
        torch.set_num_threads(req.preset.torch_threads)
    chosen = choose(scores)
    _load_weights(sess, dict(cands)[chosen.step])
    sess.selection = summary(cfg, heights, scores, chosen, time.time() - t0)
    print(f"selected the candidate at {chosen.step} samples: lowest validation success {chosen.min_success:.2f} "
          f"({chosen.worst_height_m:.2f} m), mean {chosen.mean_success:.3f}", file=sys.stderr)
