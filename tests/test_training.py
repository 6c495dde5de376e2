"""Training end to end on a tiny spec: BC then GAIL, checkpoints, resume, loadable model folder."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
from vec_helpers import TINY

from workers.errors import ConfigError, ModelFileError
from workers.skills.loader import Skill
from workers.training import TrainRequest, train
from workers.training.presets import get_preset
from workers.training.spec import load_skill_spec

ROOT = Path(__file__).resolve().parents[1]



@pytest.fixture(scope="module")
def tiny_spec(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("spec") / "tiny.yaml"
    p.write_text(textwrap.dedent(TINY))
    return p


def test_spec_errors_name_file_and_field(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.replace("work_s: 3.0", "work_s: -1"))
    with pytest.raises(ConfigError, match=r"bad\.yaml: field 'work_s'"):
        load_skill_spec(bad)
    with pytest.raises(ConfigError, match="unknown preset"):
        get_preset("nope")


def test_env_count_presets_keep_the_fast_recipe() -> None:
    """fast4/fast8 change only how the 4096 samples per rollout are split over envs."""
    import dataclasses

    fast = get_preset("fast")
    for name, n in (("fast4", 4), ("fast8", 8)):
        p = get_preset(name)
        assert p.ppo.n_envs == n and p.ppo.n_envs * p.ppo.n_steps == fast.ppo.n_envs * fast.ppo.n_steps
        same = dataclasses.replace(p, name="fast", ppo=dataclasses.replace(p.ppo, n_envs=fast.ppo.n_envs,
                                                                        n_steps=fast.ppo.n_steps))
        assert same == fast
    spec = load_skill_spec(ROOT / "workers" / "skill_specs" / "rebar_tie.yaml")
    assert spec.preset == "fast8" and spec.env.reward.w_precision == 0.25


def test_bc_gail_trains_checkpoints_and_loads(tiny_spec: Path, tmp_path: Path) -> None:
    import dataclasses

    spec = load_skill_spec(tiny_spec)
    base = get_preset("fast", "bc_gail")
    preset = dataclasses.replace(
        base, ppo=dataclasses.replace(base.ppo, n_envs=2, n_steps=256, batch_size=256),
        bc=dataclasses.replace(base.bc, epochs=2), checkpoint_every=512)
    out = tmp_path / "model"
    train(TrainRequest(spec, preset, steps=1024, seed=0, out=out, progress=False))
    t = json.loads((out / "training.json").read_text())
    assert t["samples"] == 1024 and t["method"] == "bc_gail" and t["samples_per_s"] > 0
    assert any("disc_loss" in h for h in t["history"]) and "bc_loss_last" in t["history"][0]
    assert (out / "ckpt" / "LATEST").exists()
    skill = Skill.load(out)
    env = skill.make_env()
    obs, _ = env.reset(seed=0, options={"height": 0.6, "rsi": False})
    a = skill.act(obs[None])
    assert a.shape == (1, 28) and np.all(np.abs(a) <= 1)
    # Resume continues from the checkpoint instead of starting over.
    train(TrainRequest(spec, preset, steps=1536, seed=0, out=out, resume=True, progress=False))
    assert json.loads((out / "training.json").read_text())["samples"] == 1536
    # A tampered weights file is refused.
    data = bytearray((out / "policy.safetensors").read_bytes())
    data[-1] ^= 0xFF
    (out / "policy.safetensors").write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        Skill.load(out)


def test_spec_demonstrator_timing_reaches_the_reference_and_demos(tmp_path: Path) -> None:
    from workers.training.demos import build_demonstrations, build_reference_clips

    spec_text = TINY.replace("preset: fast", "demonstrator: {lower_s: 0.5, rise_s: 0.6}\npreset: fast")
    (tmp_path / "timed.yaml").write_text(spec_text)
    spec = load_skill_spec(tmp_path / "timed.yaml")
    assert spec.demo_config().lower_s == 0.5 and spec.demo_config().rise_s == 0.6
    for clip in [*build_reference_clips(spec), *build_demonstrations(spec, np.random.default_rng(0))]:
        lo, ri = clip.meta.phases["lower"], clip.meta.phases["rise"]
        fps = clip.meta.fps
        assert abs((lo[1] - lo[0]) / fps - 0.5) <= 0.5 * 0.15 + 1.5 / fps  # time_var ±15 % on varied demos
        assert abs((ri[1] - ri[0]) / fps - 0.6) <= 0.6 * 0.15 + 1.5 / fps
    (tmp_path / "bad.yaml").write_text(spec_text.replace("lower_s: 0.5", "lower_s: -1"))
    with pytest.raises(ConfigError, match="field 'demonstrator.lower_s'"):
        load_skill_spec(tmp_path / "bad.yaml")
    (tmp_path / "typo.yaml").write_text(spec_text.replace("rise_s", "raise_s"))
    with pytest.raises(ConfigError, match="demonstrator.raise_s"):
        load_skill_spec(tmp_path / "typo.yaml")
