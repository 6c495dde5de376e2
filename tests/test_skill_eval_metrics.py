"""The tying evaluation's effort, jerk and tying-phase hand distance: measured from the rollout, finite,
and telling motions apart (a jittering policy costs more torque and jerk than the reference alone); the
card's method table shows them, and metrics without them (older evaluations) render as dashes."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from workers.skills import Skill
from workers.skills.card import _mean_of
from workers.skills.evaluate import run_episode, summarise

ROOT = Path(__file__).resolve().parents[1]


def test_effort_jerk_and_tie_distance_are_measured() -> None:
    skill = Skill.load(ROOT / "models" / "rebar_tie")
    env = skill.make_env()
    calm = run_episode(env, skill.act, 0.8, seed=3)
    rng = np.random.default_rng(0)

    def jitter(obs: np.ndarray) -> np.ndarray:  # full-scale residual noise every step
        return rng.uniform(-1.0, 1.0, size=(obs.shape[0], 28)).astype(np.float32)

    shaky = run_episode(env, jitter, 0.8, seed=3)
    for r in (calm, shaky):
        assert math.isfinite(r.effort_nm) and r.effort_nm > 0.0
        assert math.isfinite(r.jerk) and r.jerk > 0.0
    assert calm.finished and 0.0 <= calm.tie_hand_dist_m <= 0.35  # both hands near the tie point while tying
    assert calm.min_hand_dist_m <= calm.tie_hand_dist_m
    assert 0.0 < calm.lower_s < calm.completion_s  # hands reach the area before it is finished
    assert 0.0 <= calm.rise_s < 10.0  # and the worker stands up again after it
    assert shaky.jerk > 3.0 * calm.jerk
    assert shaky.effort_nm > calm.effort_nm
    row = summarise([calm], env)["0.80"]
    assert row["effort_nm"] == calm.effort_nm and row["jerk"] == calm.jerk
    assert row["tie_hand_dist_m"] == calm.tie_hand_dist_m


def test_lowering_and_rise_are_measured_as_the_real_bends_phases_are() -> None:
    """The posture timing applies the bend importer's phase detector to the body's root height: for the shipped
    skill at a slab height it tracks its kinematic reference measured the same way (the body lags a little), and
    it is far shorter than the reference's phase spans (which the detector's thresholds trim)."""
    from workers.motion import PHASE_ORDER
    from workers.motion.retarget import bend_phases

    skill = Skill.load(ROOT / "models" / "rebar_tie")
    env = skill.make_env()
    r = run_episode(env, skill.act, 0.15, seed=3)
    assert not r.fell and math.isfinite(r.lower_posture_s) and math.isfinite(r.rise_posture_s)
    ref = skill.library.reference(0.15, env.cfg.control_dt)
    ph = bend_phases(ref.qpos[:, 2])
    ref_lower = (ph["lower"][1] - ph["lower"][0]) * ref.dt
    ref_rise = (ph["rise"][1] - ph["rise"][0]) * ref.dt
    assert ref_lower - 0.1 <= r.lower_posture_s <= ref_lower + 0.4
    assert ref_rise - 0.1 <= r.rise_posture_s <= ref_rise + 0.4
    k = PHASE_ORDER.index("lower")
    span = float(ref.phase_times[k + 1] - ref.phase_times[k])  # the reference's lowering phase span
    assert r.lower_posture_s < 0.75 * span
    row = summarise([r], env)["0.15"]
    assert row["lower_posture_s"] == r.lower_posture_s and row["rise_posture_s"] == r.rise_posture_s


def test_card_means_skip_missing_values() -> None:
    rows = [{"jerk": 10.0}, {"jerk": None}, {}, {"jerk": 20.0}]
    assert _mean_of(rows, "jerk") == 15.0
    assert _mean_of([{}, {"jerk": None}], "jerk") is None


def test_style_scores_the_reference_alone_beside_the_model(tmp_path: Path) -> None:
    import json

    from site_abs.cli import main

    out = tmp_path / "style.json"
    rc = main(["style", str(ROOT / "models" / "rebar_tie"), "--sources", str(ROOT / "models" / "rebar_tie_mocap" / "demos"),
               "--heights", "0.8", "--episodes", "1", "--reference", "--json", str(out)])
    assert rc == 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["model"].endswith("(reference only)") for r in rows] == [False, True]
    assert all(r["score"] > 0.0 and r["policy_rows"] > 0 for r in rows)
    assert rows[0]["score"] != rows[1]["score"]  # two different motions, scored on the same episodes


def test_eval_refuses_a_broken_comparison_model_before_any_episode(tmp_path: Path, monkeypatch: Any) -> None:
    import shutil

    import workers.skills.card as card
    from site_abs.cli import main

    model = tmp_path / "rebar_tie"
    shutil.copytree(ROOT / "models" / "rebar_tie", model, ignore=shutil.ignore_patterns("tb", "history", "methods"))
    (model / "methods" / "broken").mkdir(parents=True)  # a comparison folder without its files

    def no_episodes(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("an episode ran before the broken comparison model was refused")

    monkeypatch.setattr(card, "evaluate", no_episodes)
    out = tmp_path / "eval"
    rc = main(["eval", str(model), "--episodes", "1", "--heights", "0.5", "--methods", "reference", "broken",
               "--out", str(out)])
    assert rc == 2
    assert not out.exists()


def test_card_machine_line_follows_the_training_preset() -> None:
    from workers.skills.card import _machine

    assert _machine({"vec_env": "batched", "vec_threads": 2, "torch_threads": 1, "update_threads": 2}) == (
        "BatchedVecEnv on 2 threads; torch threads 1 in rollouts, 2 in updates")
    assert _machine({"torch_threads": 1}).startswith("DummyVecEnv; ")  # runs from before the field existed
