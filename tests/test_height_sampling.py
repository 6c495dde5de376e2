"""Adaptive height sampling: failing heights are practised more, every height stays in training (#15)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from workers.errors import ConfigError
from workers.height_sampling import AdaptiveHeights, HeightSamplingConfig
from workers.skill_env import SkillEnv, SkillEnvConfig
from workers.skills.loader import env_config_from_dict
from workers.tie_points import TiePointsConfig
from workers.training.spec import load_skill_spec


def test_bins_cover_the_range_and_start_even() -> None:
    s = AdaptiveHeights(0.05, 1.55, HeightSamplingConfig(mode="adaptive"))
    assert s.n_bins == 30
    np.testing.assert_allclose(s.probabilities(), np.full(30, 1 / 30))
    assert s.bin_of(0.05) == 0 and s.bin_of(1.55) == 29 and s.bin_of(0.0) == 0 and s.bin_of(9.0) == 29
    rng = np.random.default_rng(0)
    h = np.array([s.draw(rng) for _ in range(3000)])
    assert h.min() >= 0.05 and h.max() <= 1.55
    counts = np.bincount([s.bin_of(x) for x in h], minlength=30)
    assert counts.min() > 50  # ~100 each


def test_failing_bins_are_drawn_more_and_the_rest_keep_the_uniform_share() -> None:
    cfg = HeightSamplingConfig(mode="adaptive", uniform_share=0.4, ema=0.2)
    s = AdaptiveHeights(0.0, 1.0, cfg)  # 20 bins
    for _ in range(60):
        for k in range(20):
            s.record(0.05 * k + 0.01, success=k != 3)  # only bin 3 fails
    p = s.probabilities()
    assert p.sum() == pytest.approx(1.0)
    assert p[3] == pytest.approx(0.4 / 20 + 0.6, abs=1e-3)  # all of the weighted share
    assert np.all(np.delete(p, 3) == pytest.approx(0.4 / 20, abs=1e-3))  # every other height stays in training
    rng = np.random.default_rng(1)
    share = np.mean([s.bin_of(s.draw(rng)) == 3 for _ in range(2000)])
    assert 0.56 < share < 0.68
    summary = s.summary()
    assert summary["episodes"] == [60] * 20 and summary["fail"][3] > 0.99
    t = AdaptiveHeights(0.0, 1.0, cfg)
    t.restore(summary)
    np.testing.assert_allclose(t.probabilities(), p, atol=1e-3)
    with pytest.raises(ConfigError, match="bin_m"):
        AdaptiveHeights(0.0, 2.0, cfg).restore(summary)


def test_config_checks() -> None:
    with pytest.raises(ConfigError, match="uniform_share"):
        HeightSamplingConfig(mode="adaptive", uniform_share=1.5)
    with pytest.raises(ConfigError, match="bin_m"):
        HeightSamplingConfig(bin_m=0.0)


def test_spec_field_and_saved_config_round_trip(tmp_path) -> None:
    from tests.vec_helpers import TINY

    f = tmp_path / "s.yaml"
    f.write_text(TINY + "height_sampling: {mode: adaptive, bin_m: 0.1}\n")
    spec = load_skill_spec(f)
    assert spec.env.height_sampling == HeightSamplingConfig(mode="adaptive", bin_m=0.1)
    assert env_config_from_dict(dataclasses.asdict(spec.env)) == spec.env
    old = dataclasses.asdict(SkillEnvConfig())
    del old["height_sampling"]  # a model trained before session 11
    assert env_config_from_dict(old).height_sampling.mode == "uniform"
    f.write_text(TINY + "height_sampling: {mode: hardest}\n")
    with pytest.raises(ConfigError, match="height_sampling.mode"):
        load_skill_spec(f)


def test_env_draws_from_the_shared_sampler_and_reports_each_episode(reference_library) -> None:
    cfg = SkillEnvConfig(height_range=(0.1, 1.5), start_phase="lower", ties=TiePointsConfig(),
                         height_sampling=HeightSamplingConfig(mode="adaptive", uniform_share=0.0, ema=1.0))
    shared = AdaptiveHeights(*cfg.height_range, cfg.height_sampling)
    shared.fail[:] = 0.0
    shared.fail[shared.bin_of(0.62)] = 1.0  # only this bin is drawn
    env = SkillEnv(reference_library, cfg, shared)
    _, info = env.reset(seed=0, options={"rsi": False, "ties": 1, "cycle_s": 0.5})
    assert 0.60 <= info["height"] <= 0.65 and env.height == info["height"]
    done = False
    while not done:
        _, _, term, trunc, info = env.step(np.zeros(28, dtype=np.float32))
        done = term or trunc
    k = shared.bin_of(env.height)
    assert shared.episodes[k] == 1 and shared.fail[k] == (0.0 if info["is_success"] else 1.0)


def test_uniform_mode_keeps_the_random_stream(reference_library) -> None:
    """The default draws its height exactly as before the sampler existed (rng.uniform over the range)."""
    env = SkillEnv(reference_library, SkillEnvConfig())
    assert env.heights is None
    _, info = env.reset(seed=11, options={"rsi": False})
    lo, hi = env.cfg.height_range
    rng = np.random.default_rng(11)  # gymnasium seeds np_random with PCG64 from the seed
    assert info["height"] == pytest.approx(float(rng.uniform(lo, hi)))


def test_a_given_height_leaves_the_episode_stream_as_before(reference_library) -> None:
    """A reset with ``options['height']`` still draws (and drops) the uniform height, in both modes, so an
    evaluation's tie counts, spacings and cycles are the same episodes as before the sampler existed."""
    uniform = SkillEnvConfig(start_phase="lower", ties=TiePointsConfig())
    adaptive = dataclasses.replace(uniform, height_sampling=HeightSamplingConfig(mode="adaptive"))
    for seed in range(4):
        draws = []
        for cfg in (uniform, adaptive):
            env = SkillEnv(reference_library, cfg)
            _, info = env.reset(seed=seed, options={"height": 0.7, "rsi": False})
            draws.append((info["ties"], info["spacing_m"], info["cycle_s"], env.data.qpos.tobytes()))
        free = SkillEnv(reference_library, uniform)
        _, info = free.reset(seed=seed, options={"rsi": False})
        assert draws[0] == draws[1]
        assert (info["ties"], info["spacing_m"], info["cycle_s"]) == draws[0][:3]
