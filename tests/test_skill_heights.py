"""Evaluation covers what a skill declares; scenarios use a skill only where its evaluation passed (#15)."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from site_abs.cli import main
from site_abs.errors import ScenarioError
from site_abs.executors import make_executor
from site_abs.scenario import load_scenario_text, with_overrides
from site_abs.site import PathPlanner
from workers.skills import evaluation_heights, height_grid, validated_range, validated_ranges

ROOT = Path(__file__).resolve().parents[1]


@given(st.integers(0, 2000), st.integers(0, 2000))
def test_grid_covers_the_whole_range_with_small_steps(a: int, b: int) -> None:
    lo, hi = min(a, b) / 1000, max(a, b) / 1000  # heights to the millimetre [m]
    g = height_grid(lo, hi)
    assert g[0] == pytest.approx(lo, abs=1e-4) and g[-1] == pytest.approx(hi, abs=1e-4)
    assert all(0 < y - x <= 0.05 + 1e-4 for x, y in zip(g, g[1:], strict=False))


def test_evaluation_heights_of_the_declared_range() -> None:
    grid, rnd = evaluation_heights(0.05, 1.6)
    assert len(grid) == 32 and grid[0] == 0.05 and grid[-1] == 1.6
    assert len(rnd) == 20 and all(0.05 <= h <= 1.6 for h in rnd)
    assert evaluation_heights(0.05, 1.6)[1] == rnd  # a fixed seed: the same heights every time
    assert len(set(rnd) - set(grid)) >= 15  # mostly heights the grid does not have


def test_validated_range_is_the_longest_passing_run() -> None:
    table = {f"{h:.2f}": {"success_rate": s} for h, s in
             [(0.05, 0.9), (0.1, 1.0), (0.15, 0.97), (0.2, 1.0), (0.25, 0.5), (0.3, 1.0)]}
    vr = validated_range(table)
    assert vr is not None and (vr.lo, vr.hi) == (0.1, 0.2)
    assert vr.failed == (0.05, 0.25)
    assert validated_range({"0.50": {"success_rate": 0.2}}) is None


def test_validated_ranges_are_every_passing_run() -> None:
    table = {f"{h:.2f}": {"success_rate": s} for h, s in
             [(0.05, 1.0), (0.1, 1.0), (0.15, 0.93), (0.2, 1.0), (0.25, 0.97), (0.3, 1.0), (0.35, 0.5), (0.4, 1.0)]}
    runs = validated_ranges(table)
    assert [(r.lo, r.hi) for r in runs] == [(0.05, 0.1), (0.2, 0.3), (0.4, 0.4)]
    assert all(r.failed == (0.15, 0.35) for r in runs)
    vr = validated_range(table)
    assert vr is not None and (vr.lo, vr.hi) == (0.2, 0.3)  # the longest (three heights)
    assert validated_ranges({"0.50": {"success_rate": 0.2}}) == ()


SCENARIO = """
name: heights
crew: {workers: [{id: w, count: 1, skill: SKILL, tool: manual_pliers}]}
calendar: {shifts: [{start: "07:00", end: "15:00"}]}
site: {bounds: [0, 0, 10, 10], entrance: [0.5, 0.5]}
work_areas:
  - {id: low, x: 2, y: 2, height: 0.3, ties: 4, kind: slab}
  - {id: high, x: 6, y: 6, height: HEIGHT, ties: 4, kind: wall}
"""


@pytest.fixture
def skill(tmp_path: Path) -> Path:
    dst = tmp_path / "tie"
    shutil.copytree(ROOT / "models" / "rebar_tie", dst, ignore=shutil.ignore_patterns("methods"))
    m = json.loads((dst / "metrics.json").read_text())
    m["validated_range"] = {"lo_m": 0.1, "hi_m": 1.2, "success_bar": 0.95, "max_gap_m": 0.05, "failed_heights_m": []}
    (dst / "metrics.json").write_text(json.dumps(m))
    return dst


def test_an_area_outside_the_validated_range_is_flagged_and_refused_by_physics(
        skill: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ok = SCENARIO.replace("SKILL", str(skill)).replace("HEIGHT", "1.2")
    assert load_scenario_text(ok, path=tmp_path / "ok.yaml").height_flags == ()
    bad = SCENARIO.replace("SKILL", str(skill)).replace("HEIGHT", "1.45")
    sc = load_scenario_text(bad, path=tmp_path / "bad.yaml")
    assert len(sc.height_flags) == 1
    assert re.search(r"area 'high' at height 1\.450 m lies outside .*0\.10-1\.20 m", sc.height_flags[0])
    f = tmp_path / "bad.yaml"
    f.write_text(bad)
    assert main(["validate", str(f)]) == 0  # the surrogate may run it, loudly flagged
    assert "warning" in capsys.readouterr().err
    with pytest.raises(ScenarioError, match="lies outside"):
        make_executor("physics").setup(with_overrides(sc, executor="physics"), PathPlanner(sc.site),
                                       np.random.default_rng(0))


def test_an_area_between_two_passing_runs_is_flagged_and_one_inside_either_is_not(
        skill: Path, tmp_path: Path) -> None:
    m = json.loads((skill / "metrics.json").read_text())
    m["validated_ranges"] = [{"lo_m": 0.1, "hi_m": 0.35, "max_gap_m": 0.05}, {"lo_m": 0.5, "hi_m": 1.2, "max_gap_m": 0.05}]
    (skill / "metrics.json").write_text(json.dumps(m))  # validated_range (the longest) stays 0.10-1.20
    text = SCENARIO.replace("SKILL", str(skill))
    assert load_scenario_text(text.replace("HEIGHT", "0.8"), path=tmp_path / "a.yaml").height_flags == ()
    sc = load_scenario_text(text.replace("height: 0.3", "height: 0.42").replace("HEIGHT", "0.8"),
                            path=tmp_path / "b.yaml")
    assert len(sc.height_flags) == 1
    assert re.search(r"area 'low' at height 0\.420 m lies outside .*0\.10-0\.35, 0\.50-1\.20 m", sc.height_flags[0])
    m["validated_ranges"] = [{"lo_m": 0.1}]
    (skill / "metrics.json").write_text(json.dumps(m))
    from workers.errors import ModelFileError

    with pytest.raises(ModelFileError, match="validated_ranges must hold lo_m and hi_m"):
        load_scenario_text(text.replace("HEIGHT", "0.8"), path=tmp_path / "c.yaml")
