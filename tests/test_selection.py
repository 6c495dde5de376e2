"""Checkpoint selection: candidates during training, validation episodes, the chosen weights ship."""

from __future__ import annotations

import dataclasses
import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
from vec_helpers import TINY

from workers.errors import ConfigError
from workers.observation import OBS_DIM
from workers.skills.loader import Skill
from workers.training import TrainRequest, train
from workers.training import selection as sel
from workers.training.checkpoint import load_tensors
from workers.training.presets import get_preset
from workers.training.spec import load_skill_spec


def test_validation_heights_one_per_bin_fixed_by_the_seed() -> None:
    cfg = sel.SelectionConfig(bins=15)
    h = cfg.heights(0.05, 1.55)
    edges = np.linspace(0.05, 1.55, 16)
    assert h.shape == (15,) and np.all((h >= edges[:-1] - 1e-9) & (h <= edges[1:] + 1e-9))
    np.testing.assert_array_equal(h, cfg.heights(0.05, 1.55))
    assert not np.array_equal(h, sel.SelectionConfig(bins=15, seed=1).heights(0.05, 1.55))


def test_the_worst_height_decides_then_the_mean_then_the_later_step() -> None:
    a = sel.CandidateScore(100, 0.75, 0.99, 0.0, 0.3)
    b = sel.CandidateScore(200, 0.875, 0.90, 0.0, 0.3)
    c = sel.CandidateScore(300, 0.875, 0.95, 0.0, 0.3)
    d = sel.CandidateScore(400, 0.875, 0.95, 0.0, 0.3)
    assert sel.choose([a, b]) is b
    assert sel.choose([a, b, c]) is c
    assert sel.choose([d, c]) is d
    s = sel.score_results(7, np.array([0.1, 0.2]), np.array([[True, False], [True, True]]),
                          np.array([[False, True], [False, False]]))
    assert (s.min_success, s.mean_success, s.fall_rate, s.worst_height_m) == (0.5, 0.75, 0.25, 0.1)


def test_config_and_spec_checks(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="selection.start"):
        sel.SelectionConfig(start=1.5)
    bad = tmp_path / "bad.yaml"
    bad.write_text(textwrap.dedent(TINY) + "selection: {every: 0}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: field 'selection.every'"):
        load_skill_spec(bad)


def test_training_keeps_candidates_and_ships_the_chosen_one(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = tmp_path / "tiny.yaml"
    p.write_text(textwrap.dedent(TINY) + "selection: {every: 512, start: 0.25, bins: 2, episodes: 1}\n")
    spec = load_skill_spec(p)
    base = get_preset("fast", "gail")
    preset = dataclasses.replace(base, ppo=dataclasses.replace(base.ppo, n_envs=2, n_steps=256, batch_size=256),
                                 checkpoint_every=1024)
    # The chooser is tested above; here the first candidate is taken, so shipping the last one would fail.
    monkeypatch.setattr("workers.training.trainer.choose", lambda scores: scores[0])
    out = tmp_path / "model"
    with pytest.raises(ConfigError, match="field 'selection' needs validation rollouts"):
        train(TrainRequest(spec, preset, steps=2048, seed=0, out=tmp_path / "refused", progress=False))
    assert not (tmp_path / "refused").exists()
    from workers.skills import validate_tie_candidate

    train(TrainRequest(spec, preset, steps=2048, seed=0, out=out, progress=False, validator=validate_tie_candidate))
    steps = [s for s, _ in sel.list_candidates(out)]
    assert steps == [512, 1024, 1536, 2048]
    t = json.loads((out / "training.json").read_text())["selection"]
    assert [c["step"] for c in t["candidates"]] == steps and t["chosen_step"] == 512
    assert len(t["heights_m"]) == 2 and t["config"]["episodes"] == 1
    shipped = load_tensors(out / "policy.safetensors")
    first = load_tensors(sel.candidate_dir(out, 512) / "policy.safetensors")
    last = load_tensors(sel.candidate_dir(out, 2048) / "policy.safetensors")
    assert all(np.array_equal(shipped[k], first[k]) for k in shipped)
    assert not all(np.array_equal(shipped[k], last[k]) for k in shipped)
    # A fresh run into the same folder chooses among its own candidates only.
    monkeypatch.setattr("workers.training.trainer.choose", lambda scores: scores[-1])
    train(TrainRequest(spec, preset, steps=1024, seed=1, out=out, progress=False, validator=validate_tie_candidate))
    assert [s for s, _ in sel.list_candidates(out)] == [512, 1024]
    assert json.loads((out / "training.json").read_text())["selection"]["chosen_step"] == 1024
    norm = load_tensors(out / "obs_norm.safetensors")
    assert np.array_equal(norm["mean"], load_tensors(sel.candidate_dir(out, 1024) / "obs_norm.safetensors")["mean"])
    assert Skill.load(out).act(np.zeros((1, OBS_DIM), dtype=np.float32)).shape == (1, 28)


def test_the_card_says_which_candidate_shipped_and_what_the_last_scored() -> None:
    from workers.skills.card import _selection_lines

    cands = [dataclasses.asdict(sel.CandidateScore(100, 0.875, 0.97, 0.01, 0.3)),
             dataclasses.asdict(sel.CandidateScore(200, 0.5, 0.9, 0.1, 0.4))]
    t = {"selection": sel.summary(sel.SelectionConfig(), np.zeros(16), [sel.CandidateScore(**c) for c in cands],
                                  sel.CandidateScore(**cands[0]), 12.0)}
    (line,) = _selection_lines(t)
    assert "candidate at 100 samples" in line and "0.88 at 0.30 m" in line and "(200) scored 0.50 / 0.900" in line
    assert _selection_lines({}) == []
