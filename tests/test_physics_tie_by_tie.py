"""Tie by tie on the site: patch planning, the physics executor, physics calibration and the surrogate.

The skill here is the shipped human-timed tying model with its residual switched off (zero action weights)
and the tie-by-tie env config: the kinematic reach reference alone, which ties 1.2-1.4 m points reliably
(the trained tie-by-tie model is checked by its card, not here).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from site_abs.calibration import load_calibration
from site_abs.errors import ScenarioError
from site_abs.executors.physics.calibrate import fit_calibration, run_rollouts
from site_abs.executors.physics.executor import PhysicsExecutor
from site_abs.executors.physics.tie_patches import tie_by_tie
from site_abs.executors.surrogate import SurrogateExecutor
from site_abs.scenario.build import load_scenario_text
from site_abs.sim import simulate
from workers.locomotion import GaitConfig
from workers.manifest import read_manifest, write_manifest
from workers.skills import Skill
from workers.tie_points import TiePointsConfig, area_spacing, patch_offsets, shift_distance
from workers.training import load_tensors, save_tensors
from workers.training.spec import load_skill_spec

ROOT = Path(__file__).resolve().parents[1]
HUMAN = ROOT / "models" / "rebar_tie_human"
SPEC = ROOT / "workers" / "skill_specs" / "rebar_tie_points.yaml"


@pytest.mark.parametrize("ties", [1, 3, 4, 5, 9, 17])
@pytest.mark.parametrize("vertical", [False, True])
def test_patches_cover_the_ties_one_pitch_apart(ties: int, vertical: bool) -> None:
    offs = patch_offsets(ties, 0.15, vertical, per_patch=4)
    assert sum(c for _, _, c in offs) == ties and all(1 <= c <= 4 for _, _, c in offs)
    assert len(offs) == math.ceil(ties / 4)
    steps = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(offs, offs[1:], strict=False)]
    assert all(s == pytest.approx(0.30) for s in steps)  # neighbours: one 2 x 2 patch width
    assert shift_distance(ties, 0.15, vertical, 4) == pytest.approx(sum(steps))
    if vertical:
        assert all(d == 0.0 for d, _, _ in offs)  # along the face only


def test_area_spacing_from_the_footprint_clipped_to_the_trained_range() -> None:
    assert area_spacing((0.0, 0.0, 1.0, 1.0), 49, False, (0.1, 0.2)) == pytest.approx(1 / 7)
    assert area_spacing((0.0, 0.0, 1.0, 1.0), 4, False, (0.1, 0.2)) == 0.2  # 0.5 m apart: clipped
    assert area_spacing((0.0, 0.0, 3.0, 0.0), 40, True, (0.1, 0.2)) == pytest.approx(0.15)  # 2 rows of 20
    assert area_spacing((1.0, 1.0, 1.0, 1.0), 4, False, (0.1, 0.2)) == 0.15  # a point area: the default


@pytest.fixture(scope="module")
def reach_model(tmp_path_factory) -> Path:
    """models/rebar_tie_human with zero residual and the tie-by-tie env config of rebar_tie_points.yaml."""
    if not (HUMAN / "policy.safetensors").is_file():
        pytest.fail(f"the shipped model {HUMAN} is missing")
    dst = tmp_path_factory.mktemp("models") / "reach_only"
    shutil.copytree(HUMAN, dst, ignore=shutil.ignore_patterns("ckpt", "tb", "methods", "ablation", "calibration.json"))
    tensors = load_tensors(dst / "policy.safetensors")
    tensors["action_net.weight"] = tensors["action_net.weight"] * 0.0
    tensors["action_net.bias"] = tensors["action_net.bias"] * 0.0
    save_tensors(dst / "policy.safetensors", tensors)
    training = json.loads((dst / "training.json").read_text())
    training["env"] = dataclasses.asdict(load_skill_spec(SPEC).env)
    (dst / "training.json").write_text(json.dumps(training))
    write_manifest(dst, [f for f in read_manifest(dst) if f != "calibration.json"])
    return dst


SCENARIO = """
name: tie_by_tie
seed: 3
executor: physics
dispatch: schedule_order
site: {{bounds: [0, 0, 8, 6], entrance: [0.5, 0.5]}}
crew:
  workers: [{{id: tier, count: 1, skill: "{skill}", tool: tying_gun}}]
calendar: {{shifts: [{{start: "07:00", end: "15:00"}}]}}
work_areas:
  - {{id: a, x: 3.0, y: 3.0, height: 1.3, ties: 6, kind: slab}}
"""


def test_physics_executor_ties_point_by_point_patch_after_patch(reach_model: Path, tmp_path: Path) -> None:
    sc = load_scenario_text(SCENARIO.format(skill=reach_model), tmp_path / "s.yaml")
    ex = PhysicsExecutor()
    run = simulate(sc, ex)
    progress = [e for e in run.events if e.kind == "progress"]
    details = [str(getattr(e, "detail", "")) for e in progress]
    assert details[-1] == "ties 6/6", details  # every tie, one progress report per tie
    assert [int(d.split()[1].split("/")[0]) for d in details] == sorted({int(d.split()[1].split("/")[0]) for d in details})
    assert any(e.kind == "finish" and e.area == "a" for e in run.events)
    assert not any(e.kind == "incident" for e in run.events)
    # 6 ties at 4 per stance: two patches, so two lowerings (the phase totals count both)
    finish = next(e for e in run.events if e.kind == "finish")
    lower = float(str(finish.detail).split("lower=")[1].split(";")[0])
    assert lower > 0.5


def test_mixed_crews_and_tools_without_a_cycle_are_refused(reach_model: Path) -> None:
    reach, plain = Skill.load(reach_model), Skill.load(HUMAN)

    @dataclasses.dataclass
    class W:
        id: str
        skill_dir: Path
        tool: object

    @dataclasses.dataclass
    class T:
        name: str
        cycle_s: float | None

    skills = {reach_model: reach, HUMAN: plain}
    assert tie_by_tie(skills, [W("a", HUMAN, T("gun", 1.0))]) is False
    assert tie_by_tie(skills, [W("a", reach_model, T("gun", 1.0))]) is True
    with pytest.raises(ScenarioError, match="tie one point per area"):
        tie_by_tie(skills, [W("a", reach_model, T("gun", 1.0)), W("b", HUMAN, T("gun", 1.0))])
    with pytest.raises(ScenarioError, match="no cycle_s"):
        tie_by_tie(skills, [W("a", reach_model, T("pliers", None))])


def test_calibration_measures_reach_per_tie_and_the_surrogate_uses_it(reach_model: Path, tmp_path: Path) -> None:
    skill = Skill.load(reach_model)
    rollouts = run_rollouts(skill, [1.2, 1.2, 1.3, 1.3, 1.4, 1.4], np.random.default_rng(0), max_s=30.0)
    # The reference alone does not tie every patch (the trained skill's card measures that); enough to fit.
    assert all(any(r.ok for r in rollouts if r.height_m == h) for h in (1.2, 1.3, 1.4)), [r.why for r in rollouts]
    for r in rollouts:
        if r.ok:
            assert len(r.reach_s) == TiePointsConfig().count[1] - 1  # one reach per tie after the first
            assert all(0.0 <= x < 5.0 for x in r.reach_s)
    cal = fit_calibration(skill, rollouts, GaitConfig(), {"command": "test"})
    assert cal.tie_by_tie is not None and all(h.reach_s is not None for h in cal.heights)
    from site_abs.calibration import save_calibration

    save_calibration(cal, reach_model)
    back = load_calibration(reach_model)
    assert back.tie_by_tie == cal.tie_by_tie and back.heights[0].reach_s == cal.heights[0].reach_s
    # The surrogate times the area as the executor works it: 6 ties = 2 patches.
    sc = load_scenario_text(SCENARIO.format(skill=reach_model).replace("executor: physics", "executor: surrogate"),
                            tmp_path / "s.yaml")
    run = simulate(sc, SurrogateExecutor())
    finish = next(e for e in run.events if e.kind == "finish")
    parts = dict(kv.split("=") for kv in str(finish.detail).split(";"))
    hp = back.at(1.3)
    assert hp.reach_s is not None
    assert float(parts["lower"]) == pytest.approx(2 * hp.phases["lower"].duration_s.quantiles[0], rel=0.5)
    tie = float(parts["tie"])
    spacing = area_spacing(sc.areas[0].footprint, 6, False, back.tie_by_tie.spacing_m)
    shift = shift_distance(6, spacing, False, 4) / back.walking_speed_mps.median
    lo = 6 * 1.0 + 4 * hp.reach_s.quantiles[0] + shift
    hi = 6 * 1.0 + 4 * hp.reach_s.quantiles[-1] + shift
    assert lo - 1e-9 <= tie <= hi + 1e-9


def test_a_worker_that_never_reaches_its_first_point_is_reseated_not_left_waiting(reach_model: Path,
                                                                                  tmp_path: Path) -> None:
    """In the tie posture (the clock held) without reaching the first point, the stall rule re-seats the worker
    as it does mid-area; then the order times out. Before, the worker waited in the lowering until the timeout."""
    from site_abs.executors.physics.config import PhysicsConfig

    dst = tmp_path / "unreachable"
    shutil.copytree(reach_model, dst)
    training = json.loads((dst / "training.json").read_text())
    training["env"]["ties"].update(reach_tol_m=0.0005, reach_feedback_per_s=0.0)  # the open loop never gets this close
    (dst / "training.json").write_text(json.dumps(training))
    write_manifest(dst, list(read_manifest(dst)))
    sc = load_scenario_text(SCENARIO.format(skill=dst).replace("ties: 6", "ties: 1"), tmp_path / "s.yaml")
    run = simulate(sc, PhysicsExecutor(PhysicsConfig(timeout_min_s=12.0)))
    incidents = [str(e.detail) for e in run.events if e.kind == "incident"]
    assert any(d.startswith("stall:") and "progress 0.00" in d for d in incidents), incidents
    assert any(d.startswith("timeout") for d in incidents), incidents


def test_the_site_world_starts_a_tie_job_as_the_skill_env_starts_an_episode(reach_model: Path) -> None:
    """From the same start (placement noise off), the site world and the skill env give the same observations
    step by step: the executor places the body moving with the reference's velocity, as the env does. Placed
    at rest, a policy trained in the env fell far more often on the site (session 12, NOTES)."""

    from site_abs.executors.physics.calibrate import patch_area
    from site_abs.executors.physics.tying import TieJob, obs_array, tie_obs
    from workers.body import joint_ranges
    from workers.observation import OBS_DIM
    from workers.tasks import WorkArea
    from workers.world import SiteWorld, WorldConfig

    sk = Skill.load(reach_model)
    cfg, h = sk.env_config, 0.3
    env = sk.make_env(start_noise_m=0.0, start_yaw_noise=0.0)
    obs_e, _ = env.reset(seed=1, options={"height": h, "rsi": False, "ties": 4, "spacing": 0.15, "cycle_s": 1.0})
    assert float(np.abs(env.data.qvel).max()) > 0.1  # the env's episode starts moving
    x, y = 2.0, 1.0
    world = SiteWorld(WorldConfig(
        n_workers=1, areas=(WorkArea((x, y, h), cfg.area_half_size, work_s=math.inf),), spawn=((x - 1.0, y, 0.0),),
        physics_dt=cfg.control_dt / cfg.substeps, substeps=cfg.substeps, max_cycles=2**62, terminate_on_fall=False,
        spawn_pos_noise_m=0.0, spawn_yaw_noise_rad=0.0, joint_noise_rad=0.0))
    world.reset(seed=0)
    job = TieJob.make("w0", 0, sk, 0, (x, y, h), 0.0, cfg.work_s, patch_area(sk, h))
    job.place(world, None)
    obs_s = obs_array(world, world.observe(), np.zeros((1, OBS_DIM)))
    tie_obs(world, [job], obs_s)
    ranges = joint_ranges()
    for k in range(30):
        assert np.abs(obs_s[0] - obs_e).max() < 1e-3, f"step {k}"
        a = sk.act(obs_e[None])[0]
        obs_e, *_ = env.step(a)
        o, _, _, _, infos = world.step({"w0": job.targets_action(a.astype(np.float64), ranges, world)})
        job.after_step(world, world.config.control_dt, bool(infos["w0"]["in_area"]), float(infos["w0"]["progress"]))
        obs_s = obs_array(world, o, obs_s)
        tie_obs(world, [job], obs_s)
