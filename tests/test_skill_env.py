"""Skill env: gymnasium checker, reward terms sum, coefficients, progress logic, falls, RSI."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from workers.observation import OBS_DIM
from workers.skill_env import SkillEnv, SkillEnvConfig
from workers.tasks import TaskRewardConfig, WorkArea, advance_progress, hands_in_area, task_reward_terms


@pytest.fixture(scope="module")
def env(reference_library) -> SkillEnv:
    return SkillEnv(reference_library, SkillEnvConfig())


def test_check_env(reference_library) -> None:
    for mode in ("residual", "absolute"):
        check_env(SkillEnv(reference_library, SkillEnvConfig(action_mode=mode)), skip_render_check=True)


def test_reward_coefficients_hand_computed() -> None:
    cfg = TaskRewardConfig()
    assert math.isclose(cfg.a_root, -math.log(0.1) / 3.0**2)
    assert math.isclose(cfg.a_hand, -math.log(0.1) / 0.5**2)
    # At the baseline distances the terms give exactly r̂_L = 0.1 (halved per Eq. 3-4).
    target = np.zeros(3)
    root = np.array([3.0, 0.0, 0.0])
    hands = np.array([[0.5, 0.0, 0.0], [0.0, 0.5, 0.0]])
    t = task_reward_terms(root, hands, target, False, cfg)
    assert math.isclose(t["task_root"], cfg.w_task * cfg.w_root * 0.1 / 2)
    assert math.isclose(t["task_hands"], cfg.w_task * cfg.w_hands * (0.1 / 2 + 0.1 / 2))
    assert t["task_precision"] == 0.0  # the paper's reward by default
    done = task_reward_terms(root, hands, target, True, cfg)
    assert sum(done.values()) == cfg.w_task  # R^T = 1 when finished, weighted by ω^T


def test_precision_term_hand_computed_and_narrower_than_the_hands_term() -> None:
    cfg = TaskRewardConfig(w_precision=0.25, precision_baseline_m=0.1)
    assert math.isclose(cfg.a_precision, -math.log(0.1) / 0.1**2)
    target, root = np.zeros(3), np.zeros(3)
    at_l = task_reward_terms(root, np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.1]]), target, False, cfg)
    assert math.isclose(at_l["task_precision"], cfg.w_task * 0.25 * (0.1 / 2 + 0.1 / 2))
    # Between 3 and 6 cm from the tie point the precision term still changes a lot; the hands term barely.
    near = task_reward_terms(root, np.full((2, 3), 0.03 / math.sqrt(3)), target, False, cfg)
    edge = task_reward_terms(root, np.full((2, 3), 0.06 / math.sqrt(3)), target, False, cfg)
    assert near["task_precision"] / edge["task_precision"] > 1.5
    assert near["task_hands"] / edge["task_hands"] < 1.05
    assert task_reward_terms(root, np.zeros((2, 3)), target, True, cfg)["task_precision"] == 0.0
    with pytest.raises(ValueError, match="w_precision"):
        TaskRewardConfig(w_precision=-0.1)


def test_reward_terms_sum_to_reward(env: SkillEnv) -> None:
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(40):
        _, reward, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, 28).astype(np.float32))
        assert math.isclose(reward, sum(info["reward_terms"].values()), rel_tol=1e-12, abs_tol=1e-12)
        if term or trunc:
            break


def test_progress_only_with_both_hands_in_area() -> None:
    area = WorkArea(center=(0.0, 0.0, 0.5), half_size=(0.1, 0.1, 0.1), work_s=2.0)
    inside = np.array([[0.05, 0.0, 0.5], [0.0, -0.05, 0.45]])
    one_out = np.array([[0.05, 0.0, 0.5], [0.0, -0.3, 0.45]])
    assert hands_in_area(inside, area) and not hands_in_area(one_out, area)
    assert advance_progress(0.2, False, 0.5, area) == 0.2
    assert math.isclose(advance_progress(0.2, True, 0.5, area), 0.45)
    assert advance_progress(0.99, True, 0.5, area) == 1.0


def test_obs_shape_and_rsi(env: SkillEnv) -> None:
    obs, info = env.reset(seed=1, options={"height": 0.8, "rsi": True, "start_time": 3.0})
    assert obs.shape == (OBS_DIM,) and np.all(np.isfinite(obs))
    assert info["rsi"] and abs(info["start_time"] - 3.0) < 0.05
    obs0, info0 = env.reset(seed=1, options={"height": 0.8, "rsi": False})
    assert info0["start_time"] == 0.0 and not np.allclose(obs, obs0)


def test_fall_terminates(env: SkillEnv) -> None:
    env.reset(seed=0, options={"height": 1.2, "rsi": False})
    env.data.qpos[2] = 0.12  # lay the worker flat on its back on the floor
    env.data.qpos[3:7] = [np.cos(np.pi / 4), 0.0, -np.sin(np.pi / 4), 0.0]
    _, _, term, _, info = env.step(np.zeros(28, np.float32))
    assert term and info["fallen"] and info["is_success"] is False
