"""REBA, RULA, OWAS and ISO 11226 (site_abs.ergonomics): tables against published sheets, worked examples,
property tests of the scoring, and the humanoid's angles and scores in known postures."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from site_abs.ergonomics import (
    PostureSampler,
    TaskFactors,
    angles_from_clip,
    angles_from_data,
    angles_from_qpos,
    assess_qpos,
    iso11226,
    owas,
    reba,
    rula,
    score_angles,
    stack_angles,
    summarise,
    summarise_by,
)
from site_abs.ergonomics.iso11226 import Zone
from workers.body import JOINT_NAMES, BodyIndex
from workers.errors import ConfigError
from workers.motion.kinematics import default_model

FPS = 30.0


def _rows(text: str) -> np.ndarray:
    return np.array([[int(x) for x in row.split()] for row in text.strip().splitlines()])


# --- REBA tables ----------------------------------------------------------------------------------

def test_reba_tables_match_the_published_worksheet_layout():
    """REBA Tables A, B and C, hand-transcribed row by row in the layout of the REBA Employee Assessment
    Worksheet (based on Hignett & McAtamney 2000, Tables A-C): Table A rows trunk 1-5 with columns
    neck 1-3 x legs 1-4; Table B rows upper arm 1-6 with columns lower arm 1-2 x wrist 1-3; Table C rows
    score A 1-12, columns score B 1-12."""
    table_a = _rows("""
        1 2 3 4  1 2 3 4  3 3 5 6
        2 3 4 5  3 4 5 6  4 5 6 7
        2 4 5 6  4 5 6 7  5 6 7 8
        3 5 6 7  5 6 7 8  6 7 8 9
        4 6 7 8  6 7 8 9  7 8 9 9""")
    table_b = _rows("""
        1 2 2  1 2 3
        1 2 3  2 3 4
        3 4 5  4 5 5
        4 5 5  5 6 7
        6 7 8  7 8 8
        7 8 8  8 9 9""")
    table_c = _rows("""
        1 1 1 2 3 3 4 5 6 7 7 7
        1 2 2 3 4 4 5 6 6 7 7 8
        2 3 3 3 4 5 6 7 7 8 8 8
        3 4 4 4 5 6 7 8 8 9 9 9
        4 4 4 5 6 7 8 8 9 9 9 9
        6 6 6 7 8 8 9 9 10 10 10 10
        7 7 7 8 9 9 9 10 10 11 11 11
        8 8 8 9 10 10 10 10 10 11 11 11
        9 9 9 10 10 10 11 11 11 12 12 12
        10 10 10 11 11 11 11 12 12 12 12 12
        11 11 11 11 12 12 12 12 12 12 12 12
        12 12 12 12 12 12 12 12 12 12 12 12""")
    np.testing.assert_array_equal(reba.TABLE_A.reshape(5, 12), table_a)
    np.testing.assert_array_equal(reba.TABLE_B.reshape(6, 6), table_b)
    np.testing.assert_array_equal(reba.TABLE_C, table_c)
    # Cells read off directly: Table A trunk 3/neck 2/legs 2 = 5, Table B upper arm 4/lower arm 2/wrist 3 = 7,
    # Table C score A 6/score B 9 = 10.
    assert reba.table_a(3, 2, 2) == 5 and reba.table_b(4, 2, 3) == 7 and reba.table_c(6, 9) == 10


def test_reba_body_part_rules_of_the_paper():
    """Hignett & McAtamney (2000) Tables 1-2 (as reprinted in Fundamentals and Assessment Tools for
    Occupational Ergonomics, ch. 42, Table 42.2): trunk upright 1, 0-20° flexion/extension 2, 20-60°
    flexion or > 20° extension 3, > 60° flexion 4, +1 twisting or side flexed; neck 0-20° flexion 1, > 20°
    flexion or extension 2; legs bilateral 1 / unilateral 2, +1 knees 30-60°, +2 knees > 60°."""
    assert reba.trunk_score([0, 15, -15, 40, -25, 75]).tolist() == [1, 2, 2, 3, 3, 4]
    assert reba.trunk_score(75, True) == 5
    assert reba.neck_score([10, 30, -15]).tolist() == [1, 2, 2]
    assert reba.neck_score(30, True) == 3
    assert reba.legs_score([True, False, True, True], [0, 0, 45, 90]).tolist() == [1, 2, 2, 3]
    assert reba.legs_score(False, 90) == 4
    assert reba.upper_arm_score([0, -30, 30, 60, 120]).tolist() == [1, 2, 2, 3, 4]
    assert reba.upper_arm_score(120, True, True) == 6 and reba.upper_arm_score(0, supported=True) == 1
    assert reba.lower_arm_score([80, 30, 120]).tolist() == [1, 2, 2]
    assert reba.wrist_score([10, 20]).tolist() == [1, 2] and reba.wrist_score(20, True) == 3
    # Worksheet: load < 11 lb 0, 11-22 lb 1, > 22 lb 2, +1 shock; activity +1 each.
    assert reba.load_score([2, 7, 12]).tolist() == [0, 1, 2] and reba.load_score(12, True) == 3
    assert reba.activity_score(True, True, True) == 3
    # Action levels: 1 negligible, 2-3 low, 4-7 medium, 8-10 high, 11-15 very high.
    assert reba.action_level(range(1, 16)).tolist() == [0, 1, 1, 2, 2, 2, 2, 3, 3, 3, 4, 4, 4, 4, 4]


def test_reba_worked_examples_of_the_ergonomics_metrics_package():
    """Worked examples published with the ``ergonomics-metrics`` package (PyPI; github.com/rs9000/ergonomics,
    README "Test"): Pose Left neck 2, trunk 2, legs 2, upper arm 1, lower arm 2, wrist 3 -> A 4, B 3, C 4,
    REBA 4; Pose Right the same with wrist 2 -> A 4, B 2, C 4, REBA 4 (no load, coupling or activity)."""
    left = reba.reba_from_parts(trunk=2, neck=2, legs=2, upper_arm=1, lower_arm=2, wrist=3)
    right = reba.reba_from_parts(trunk=2, neck=2, legs=2, upper_arm=1, lower_arm=2, wrist=2)
    assert (int(left.score_a), int(left.score_b), int(left.table_c), int(left.score)) == (4, 3, 4, 4)
    assert (int(right.score_a), int(right.score_b), int(right.table_c), int(right.score)) == (4, 2, 4, 4)
    assert int(left.action_level) == 2  # 4-7: medium


def test_reba_full_sheet_from_angles():
    """A full REBA sheet from angles, every step checked by hand against the tables: trunk 45° flexed and
    twisted (3 + 1 = 4), neck 25° (2), both feet down with knees 50° (1 + 1 = 2) -> Table A 6; load 8 kg
    (1) -> score A 7. Upper arm 100° (4), elbow 80° (1), wrist 20° (2) -> Table B 5; coupling fair (1) ->
    score B 6. Table C (7, 6) = 9; static posture (+1) -> REBA 10, action level 3 (high)."""
    trunk = reba.trunk_score(45, True)
    neck = reba.neck_score(25)
    legs = reba.legs_score(True, 50)
    r = reba.reba_from_parts(trunk, neck, legs, reba.upper_arm_score(100), reba.lower_arm_score(80),
                             reba.wrist_score(20), reba.load_score(8), reba.COUPLING["fair"],
                             reba.activity_score(static=True))
    assert (int(r.table_a), int(r.score_a), int(r.table_b), int(r.score_b)) == (6, 7, 5, 6)
    assert (int(r.table_c), int(r.score), int(r.action_level)) == (9, 10, 3)


# --- RULA tables ----------------------------------------------------------------------------------

#: RULA Table A of the Cornell University worksheet (A. Hedge, 2001): rows upper arm 1-6 x lower arm 1-3,
#: columns wrist 1-4 x twist 1-2 (transcribed from the worksheet's printed table).
CORNELL_RULA_TABLE_A = """
    1 2 2 2 2 3 3 3
    2 2 2 2 3 3 3 3
    2 3 2 3 3 3 4 4
    2 2 2 3 3 3 4 4
    2 2 2 3 3 3 4 4
    2 3 3 3 3 4 4 5
    2 3 3 3 4 4 5 5
    2 3 3 3 4 4 5 5
    2 3 3 4 4 4 5 5
    3 4 4 4 4 4 5 5
    3 4 4 4 4 4 5 5
    3 4 4 5 5 5 6 6
    5 5 5 5 5 6 6 7
    5 6 6 6 6 7 7 7
    6 6 6 7 7 7 7 8
    7 7 7 7 7 8 8 9
    7 8 8 8 8 9 9 9
    9 9 9 9 9 9 9 9"""


def test_rula_table_a_is_the_paper_table_not_the_cornell_worksheet():
    """RULA Table A as printed in McAtamney & Corlett (1993) Table 1 (rows upper arm x lower arm, columns
    wrist x twist). The Cornell worksheet's Table A differs from it in 31 of the 144 cells (e.g. upper
    arm 2 / lower arm 1 / wrist 1 / twist 2: paper 3, worksheet 2); both agree on the cells of the
    worksheet's own worked example (upper arm 3, lower arm 2, wrist 4, twist 2 = 5)."""
    paper = _rows("""
        1 2 2 2 2 3 3 3
        2 2 2 2 3 3 3 3
        2 3 3 3 3 3 4 4
        2 3 3 3 3 4 4 4
        3 3 3 3 3 4 4 4
        3 4 4 4 4 4 5 5
        3 3 4 4 4 4 5 5
        3 4 4 4 4 4 5 5
        4 4 4 4 4 5 5 5
        4 4 4 4 4 5 5 5
        4 4 4 4 4 5 5 5
        4 4 4 5 5 5 6 6
        5 5 5 5 5 6 6 7
        5 6 6 6 6 7 7 7
        6 6 6 7 7 7 7 8
        7 7 7 7 7 8 8 9
        8 8 8 8 8 9 9 9
        9 9 9 9 9 9 9 9""")
    np.testing.assert_array_equal(rula.TABLE_A.reshape(18, 8), paper)
    cornell = _rows(CORNELL_RULA_TABLE_A)
    assert int((cornell != paper).sum()) == 31
    assert rula.table_a(2, 1, 1, 2) == 3 and cornell[3, 1] == 2
    assert rula.table_a(3, 2, 4, 2) == 5 == cornell[7, 7]


def test_rula_tables_b_and_c():
    """RULA Table B (paper Table 2; rows neck 1-6, columns trunk 1-6 x legs 1-2; rows 1-4 as printed on
    the Cornell worksheet, which agrees with the paper there) and the grand-score table (paper Figure 6).
    The paper: "For a grand score of 1 or 2, the working posture would have scored 2 or less for both body
    segment groups A and B, and the scores for muscle use and force would be 0."""
    table_b = _rows("""
        1 3 2 3 3 4 5 5 6 6 7 7
        2 3 2 3 4 5 5 5 6 7 7 7
        3 3 3 4 4 5 5 6 6 7 7 7
        5 5 5 6 6 7 7 7 7 7 8 8
        7 7 7 7 7 8 8 8 8 8 8 8
        8 8 8 8 8 8 8 9 9 9 9 9""")
    np.testing.assert_array_equal(rula.TABLE_B.reshape(6, 12), table_b)
    np.testing.assert_array_equal(rula.TABLE_C[0], [1, 2, 3, 3, 4, 5, 5])
    np.testing.assert_array_equal(rula.TABLE_C[:, 0], [1, 2, 3, 3, 4, 4, 5, 5])
    np.testing.assert_array_equal(rula.TABLE_C[-1], [5, 5, 6, 7, 7, 7, 7])
    c, d = np.meshgrid(np.arange(1, 14), np.arange(1, 14), indexing="ij")
    grand = rula.table_c(c, d)
    assert np.all((c[grand <= 2] <= 2) & (d[grand <= 2] <= 2))
    assert rula.table_c(13, 13) == 7 and rula.table_c(8, 7) == 7
    assert rula.action_level(range(1, 8)).tolist() == [1, 1, 2, 2, 3, 3, 4]


def test_rula_body_part_rules_of_the_paper():
    """McAtamney & Corlett (1993) Figures 1-2 and the force/load text: neck 0-10° 1, 10-20° 2, > 20° 3,
    extension 4; trunk upright/supported 1, 0-20° 2, 20-60° 3, > 60° 4; force 0 below 2 kg, 1 for 2-10 kg
    intermittent, 2 for 2-10 kg static or repeated and for > 10 kg intermittent, 3 for > 10 kg static or
    repeated or with rapid build-up / jolting."""
    assert rula.neck_score([5, 15, 30, -10]).tolist() == [1, 2, 3, 4]
    assert rula.neck_score(30, True, True) == 5
    assert rula.trunk_score([0, 15, 40, 70]).tolist() == [1, 2, 3, 4]
    assert rula.trunk_score(70, True, True) == 6 and rula.trunk_score(40, supported=True) == 1
    assert rula.upper_arm_score([10, -30, 30, 60, 100]).tolist() == [1, 2, 2, 3, 4]
    assert rula.upper_arm_score(100, True, True) == 6
    assert rula.lower_arm_score([80, 30, 120]).tolist() == [1, 2, 2] and rula.lower_arm_score(80, True) == 2
    assert rula.wrist_score([0, 10, 30]).tolist() == [1, 2, 3] and rula.wrist_score(30, True) == 4
    assert rula.force_score([1, 5, 5, 12, 12, 1], [False, False, True, False, True, False],
                            [False, False, False, False, False, True]).tolist() == [0, 1, 2, 2, 3, 3]
    assert rula.muscle_use_score(False, True) == 1 and rula.legs_score([True, False]).tolist() == [1, 2]


def test_rula_worked_example_of_the_cornell_worksheet():
    """Worked example of the Cornell University RULA Employee Assessment Worksheet (A. Hedge, 2001), as
    transcribed in a public RULA implementation's table tests: upper arm 3, lower arm 2, wrist 4, wrist
    twist 2 -> posture A 5; muscle use +1, force +1 -> wrist & arm score 7; neck 3, trunk 2, legs 1 ->
    posture B 3; +1 +1 -> neck, trunk & leg score 5; Table C (7, 5) -> final score 7 (investigate and
    implement change now, action level 4)."""
    r = rula.rula_from_parts(upper_arm=3, lower_arm=2, wrist=4, wrist_twist=2, neck=3, trunk=2, legs=1,
                             muscle_use_a=1, force_a=1)
    assert (int(r.table_a), int(r.score_c), int(r.table_b), int(r.score_d)) == (5, 7, 3, 5)
    assert (int(r.score), int(r.action_level)) == (7, 4)


def test_rula_published_posture_b_step():
    """Posture B step of a published RULA application (Figure 6 of the paper reproduced at
    th4.ilovetranslation.com/quGn8IdUhfL=d): trunk 3 + 1 twist + 1 side bend = 5, both legs down = 1,
    Table B -> posture B 6 (the neck score, not quoted there, gives 6 for every neck score 1-3)."""
    trunk = rula.trunk_score(40, twisted=True, side_bending=True)
    assert trunk == 5
    assert rula.table_b([1, 2, 3], trunk, rula.legs_score(True)).tolist() == [6, 6, 6]


# --- OWAS -----------------------------------------------------------------------------------------

def test_owas_codes_and_action_categories():
    """OWAS codes (Karhu et al. 1977: back 4, arms 3, legs 7, load 3 classes) and action-category cells
    of the 1981 table (back-arms-legs, loads 1-3): 1-1-2 (1,1,1); 2-1-4 (3,3,3); 2-2-4 (3,4,4);
    3-1-5 (4,4,4); 4-3-1 (4,4,4); 1-3-7 (1,1,2); 2-1-7 (2,3,3). Categories are non-decreasing in the
    arms and load codes throughout the table."""
    cells = {(1, 1, 2): (1, 1, 1), (2, 1, 4): (3, 3, 3), (2, 2, 4): (3, 4, 4), (3, 1, 5): (4, 4, 4),
             (4, 3, 1): (4, 4, 4), (1, 3, 7): (1, 1, 2), (2, 1, 7): (2, 3, 3)}
    for (b, a, g), acs in cells.items():
        assert owas.action_category(b, a, g, [1, 2, 3]).tolist() == list(acs)
    assert np.all(np.diff(owas.ACTION_CATEGORY, axis=1) >= 0) and np.all(np.diff(owas.ACTION_CATEGORY, axis=3) >= 0)
    assert owas.back_code([0, 30, 0, 30, -30], [0, 0, 25, 0, 0], [0, 0, 0, 25, 0]).tolist() == [1, 2, 3, 4, 2]
    assert owas.arms_code([False, True, True], [False, False, True]).tolist() == [1, 2, 3]
    feet = [[True, True], [True, False], [True, True], [True, False], [True, True], [False, False]]
    knees = [[0, 0], [0, 0], [60, 60], [60, 0], [60, 0], [0, 0]]
    assert owas.legs_code(feet, knees).tolist() == [2, 3, 4, 5, 2, 7]
    assert owas.legs_code([True, True], [90, 90], kneeling=True) == 6
    assert owas.legs_code([True, True], [0, 0], walking=True) == 7 and owas.legs_code([True, True], [0, 0], sitting=True) == 1
    assert owas.load_code([5, 10, 15, 25]).tolist() == [1, 1, 2, 3]
    assert int(owas.owas_from_codes(2, 1, 4, 1).code) == 2141


# --- ISO 11226 ------------------------------------------------------------------------------------

def test_iso11226_zones_and_holding_times():
    """ISO 11226:2000 clauses 4.2, 4.3 and 4.4.1 limits, and the holding-time lines (trunk 4 min at 20° to
    1 min at 60°, head 8 min at 25° to 1 min at 85°, upper arm 3 min at 20° to 1 min at 60°)."""
    z = Zone
    assert iso11226.trunk_zone([10, 40, 70, -20]).tolist() == [z.ACCEPTABLE, z.CONDITIONAL, z.NOT_RECOMMENDED,
                                                               z.NOT_RECOMMENDED]
    assert iso11226.trunk_zone(40, full_support=True) == z.ACCEPTABLE and iso11226.trunk_zone(10, True) == 3
    assert iso11226.head_zone([10, 50, 90], [10, 10, 10]).tolist() == [1, 2, 3]
    assert iso11226.head_zone([10, 10], [30, -10]).tolist() == [3, 3]
    assert iso11226.upper_arm_zone([10, 40, 70]).tolist() == [1, 2, 3]
    assert iso11226.upper_arm_zone(10, retroflexion_deg=20) == 3 and iso11226.upper_arm_zone(40, arm_support=True) == 1
    # Boundary angles belong to the lower (acceptable) zone, so the lines are checked just inside them.
    np.testing.assert_allclose(iso11226.trunk_max_holding_s([21, 40, 60]), [235.5, 150, 60])
    np.testing.assert_allclose(iso11226.head_max_holding_s([26, 55, 85]), [473, 270, 60])
    np.testing.assert_allclose(iso11226.upper_arm_max_holding_s([21, 40, 60]), [177, 120, 60])
    assert np.isinf(iso11226.trunk_max_holding_s(20)) and iso11226.trunk_max_holding_s(70) == 0


def test_iso11226_holding_verdict():
    """A 40° trunk hold is acceptable for 150 s: a 100 s hold stays conditional, a 200 s hold becomes not
    recommended; acceptable frames in between are untouched."""
    fps = 2.0
    incl = np.concatenate([np.full(200, 40.0), np.full(4, 5.0), np.full(400, 40.0)])
    v = iso11226.holding_verdict(iso11226.trunk_zone(incl), iso11226.trunk_max_holding_s(incl), fps)
    assert set(v[:200].tolist()) == {2} and set(v[200:204].tolist()) == {1} and set(v[204:].tolist()) == {3}
    with pytest.raises(ConfigError):
        iso11226.holding_verdict(v, 1.0, 0.0)


# --- properties -----------------------------------------------------------------------------------

def test_tables_are_monotone_in_every_input():
    """Every REBA and RULA table is non-decreasing along each of its axes."""
    for t in (reba.TABLE_A, reba.TABLE_B, reba.TABLE_C, rula.TABLE_A, rula.TABLE_B, rula.TABLE_C):
        for ax in range(t.ndim):
            assert np.all(np.diff(t, axis=ax) >= 0)


angle = st.floats(-180, 180, allow_nan=False)
more = st.floats(0, 120, allow_nan=False)
flag = st.booleans()


@settings(max_examples=200, deadline=None)
@given(trunk=angle, neck=angle, knee=st.floats(0, 160), ua=angle, elbow=st.floats(0, 160), wrist=angle,
       d=more, part=st.sampled_from(["trunk", "neck", "knee", "ua", "wrist"]), flags=st.lists(flag, min_size=6, max_size=6))
def test_reba_monotone_in_deviation_and_in_range(trunk, neck, knee, ua, elbow, wrist, d, part, flags):
    """Moving one angle further from neutral (same direction) never lowers REBA; scores stay in 1-15."""
    def score(v):
        a = dict(trunk=trunk, neck=neck, knee=knee, ua=ua, wrist=wrist) | v
        r = reba.reba_from_parts(reba.trunk_score(a["trunk"], flags[0]), reba.neck_score(a["neck"], flags[1]),
                                 reba.legs_score(flags[2], a["knee"]), reba.upper_arm_score(a["ua"], flags[3], flags[4]),
                                 reba.lower_arm_score(elbow), reba.wrist_score(a["wrist"], flags[5]))
        return int(r.score)
    base = dict(trunk=trunk, neck=neck, knee=knee, ua=ua, wrist=wrist)[part]
    sign = 1.0 if base >= 0 or part == "knee" else -1.0
    s0, s1 = score({part: base}), score({part: base + sign * d})
    assert 1 <= s0 <= 15 and s1 >= s0


@settings(max_examples=200, deadline=None)
@given(trunk=angle, neck=st.floats(0, 180), ua=angle, wrist=angle, elbow=st.floats(0, 160), d=more,
       part=st.sampled_from(["trunk", "neck", "ua", "wrist"]), flags=st.lists(flag, min_size=6, max_size=6),
       load=st.floats(0, 30), twist=flag)
def test_rula_monotone_in_deviation_and_in_range(trunk, neck, ua, wrist, elbow, d, part, flags, load, twist):
    """Moving one angle further from neutral (same direction; neck in flexion) never lowers RULA; the
    grand score stays in 1-7."""
    def score(v):
        a = dict(trunk=trunk, neck=neck, ua=ua, wrist=wrist) | v
        force = rula.force_score(load, flags[5])
        r = rula.rula_from_parts(rula.upper_arm_score(a["ua"], flags[0]), rula.lower_arm_score(elbow, flags[1]),
                                 rula.wrist_score(a["wrist"], flags[2]), rula.wrist_twist_score(twist),
                                 rula.neck_score(a["neck"], flags[3]), rula.trunk_score(a["trunk"], flags[4]),
                                 rula.legs_score(flags[5]), rula.muscle_use_score(flags[0]), force)
        return int(r.score)
    base = dict(trunk=trunk, neck=neck, ua=ua, wrist=wrist)[part]
    sign = 1.0 if base >= 0 else -1.0
    s0, s1 = score({part: base}), score({part: base + sign * d})
    assert 1 <= s0 <= 7 and s1 >= s0


@settings(max_examples=200, deadline=None)
@given(flex=angle, twist=angle, side=angle, knees=st.lists(st.floats(0, 160), min_size=2, max_size=2),
       feet=st.lists(flag, min_size=2, max_size=2), arms=st.lists(flag, min_size=2, max_size=2),
       kneel=flag, walk=flag, load=st.floats(0, 50), more_load=st.floats(0, 50))
def test_owas_in_range_and_monotone_in_load(flex, twist, side, knees, feet, arms, kneel, walk, load, more_load):
    """Every posture gets a valid 4-digit code and AC 1-4; a heavier load never lowers the category."""
    back = owas.back_code(flex, twist, side)
    legs = owas.legs_code(feet, knees, kneeling=kneel, walking=walk)
    a = owas.arms_code(*arms)
    r0 = owas.owas_from_codes(back, a, legs, owas.load_code(load))
    r1 = owas.owas_from_codes(back, a, legs, owas.load_code(load + more_load))
    assert 1 <= int(r0.back) <= 4 and 1 <= int(r0.arms) <= 3 and 1 <= int(r0.legs) <= 7
    assert 1 <= int(r0.action_category) <= 4 and int(r1.action_category) >= int(r0.action_category)


def test_out_of_range_scores_are_rejected():
    with pytest.raises(ConfigError, match="trunk"):
        reba.table_a(6, 1, 1)
    with pytest.raises(ConfigError, match="wrist twist"):
        rula.table_a(1, 1, 1, 3)
    with pytest.raises(ConfigError, match="legs"):
        owas.action_category(1, 1, 8, 1)
    with pytest.raises(ConfigError, match="finite"):
        reba.trunk_score(float("nan"))
    with pytest.raises(ConfigError, match="coupling"):
        TaskFactors(coupling=5)


# --- the humanoid ---------------------------------------------------------------------------------

def _pose(**joints: float) -> np.ndarray:
    """One single-worker qpos (standing root, default pose) with the given hinges set [rad], shape (1, nq)."""
    model = default_model()
    q = np.zeros((1, model.nq))
    q[0, 2], q[0, 3] = 0.97, 1.0
    for name, val in joints.items():
        q[0, 7 + JOINT_NAMES.index(name)] = val
    return q


def test_angles_of_known_joint_settings():
    """Joint angles come back as the posture angles they define; the whole body pitched 30° forward about
    the feet reads as 30° of trunk flexion (chest-over-pelvis from vertical)."""
    a = angles_from_qpos(_pose(neck_y=0.4, shoulder_flex_l=1.0, shoulder_abd_r=0.6, elbow_l=1.2, wrist_r=-0.3,
                               knee_r=1.0, abdomen_z=0.3), FPS)
    deg = np.degrees
    np.testing.assert_allclose(a.neck_flexion, deg(0.4), atol=1e-9)
    np.testing.assert_allclose(a.upper_arm_flexion[0, 0], deg(1.0), atol=1e-9)
    np.testing.assert_allclose(a.upper_arm_abduction[0, 1], deg(0.6), atol=1e-9)
    np.testing.assert_allclose([a.elbow_flexion[0, 0], a.wrist_flexion[0, 1], a.knee_flexion[0, 1]],
                               deg([1.2, -0.3, 1.0]), atol=1e-9)
    np.testing.assert_allclose(a.trunk_twist, deg(0.3), atol=1e-9)
    assert abs(a.trunk_flexion[0]) < 1e-9 and not a.arm_above_shoulder.any()
    side = angles_from_qpos(_pose(abdomen_x=0.2), FPS)
    assert -deg(0.2) < side.trunk_side_bend[0] < -1.0  # bends to the right, the chest vector less than the joint
    pitched = _pose()
    half = np.radians(15.0)
    pitched[0, 3:7] = [np.cos(half), 0.0, np.sin(half), 0.0]
    p = angles_from_qpos(pitched, FPS)
    np.testing.assert_allclose([p.trunk_flexion[0], p.trunk_sagittal[0]], [30.0, 30.0], atol=1e-9)
    over = angles_from_qpos(_pose(shoulder_flex_l=2.0, shoulder_flex_r=2.0), FPS)
    assert over.arm_above_shoulder.all()


def test_foot_support_matches_the_kinematics_geom_floor_test(tying_clips):
    """Feet bear weight exactly when workers.motion.kinematics.geom_lowest_z puts the foot box within
    3 cm of the floor (the stepping phase lifts each foot in turn), over every frame of a clip."""
    import mujoco

    from workers.motion.kinematics import geom_lowest_z

    clip = tying_clips[0.8]
    model = default_model()
    data = mujoco.MjData(model)
    feet = np.array([model.geom("foot_l").id, model.geom("foot_r").id])
    low = np.empty((clip.num_frames, 2))
    for k in range(clip.num_frames):
        data.qpos[:] = clip.qpos[k]
        mujoco.mj_kinematics(model, data)
        low[k] = geom_lowest_z(model, data, feet)
    a = angles_from_clip(clip)
    np.testing.assert_array_equal(a.foot_down, low <= 0.03)
    assert (~a.foot_down).any(axis=0).all()  # each foot is lifted at some point


def test_angles_from_data_match_the_qpos_path():
    import mujoco

    model = default_model()
    q = _pose(abdomen_y=0.6, knee_l=0.8, elbow_r=1.0)
    data = mujoco.MjData(model)
    data.qpos[:] = q[0]
    mujoco.mj_kinematics(model, data)
    a, b = angles_from_data(model, data, BodyIndex.from_model(model)), angles_from_qpos(q, FPS)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(np.asarray(x, float), np.asarray(y, float))
    two = stack_angles([a, a])
    assert two.num_frames == 2 and two.knee_flexion.shape == (2, 2)


def test_posture_sampler_frames_later_are_the_angles_now_bit_for_bit():
    """The physics executor copies posture frames and turns them into angles once per segment: the batch of
    frames must give exactly the angles each state gives on its own, whatever the pose (random roots and
    joints, some walking), and a frame must not change when ``data`` moves on."""
    import mujoco

    model = default_model()
    data, idx = mujoco.MjData(model), BodyIndex.from_model(model)
    sampler = PostureSampler(model, idx)
    rng = np.random.default_rng(3)
    frames, each = [], []
    for _ in range(200):
        data.qpos[:3] = rng.normal(size=3)
        quat = rng.normal(size=4)
        data.qpos[3:7] = quat / np.linalg.norm(quat)
        data.qpos[7:] = rng.uniform(-1.2, 1.2, size=model.nq - 7)
        data.qvel[:2] = rng.uniform(-0.6, 0.6, size=2)
        mujoco.mj_kinematics(model, data)
        frames.append(sampler.frame(data))
        each.append(angles_from_data(model, data, idx))
    data.qpos[:] = 0.0
    mujoco.mj_kinematics(model, data)  # the frames are copies: moving data on does not touch them
    batch, one_by_one = sampler.angles(frames), stack_angles(each)
    for name, x, y in zip(batch._fields, batch, one_by_one, strict=True):
        assert np.array_equal(x, y), name
    assert 0 < int(batch.walking.sum()) < 200
    with pytest.raises(ConfigError, match="at least one frame"):
        sampler.angles([])


def test_standing_pose_scores_low():
    """Standing in the default pose: REBA 1 (negligible), RULA 2 (action level 1; the straight elbow scores
    lower arm 2), OWAS 1121 (AC1), every ISO 11226 part acceptable."""
    s = assess_qpos(np.repeat(_pose(), 3, axis=0), FPS).scores
    assert s.reba.score.tolist() == [1, 1, 1] and s.reba.action_level.tolist() == [0, 0, 0]
    assert s.rula.score.tolist() == [2, 2, 2] and s.rula.action_level.tolist() == [1, 1, 1]
    assert s.owas.code.tolist() == [1121] * 3 and s.owas.action_category.tolist() == [1] * 3
    assert {int(v) for v in np.concatenate([s.iso.trunk, s.iso.head, s.iso.upper_arm])} == {1}


@pytest.fixture(scope="module")
def tying_clips():
    from workers.motion.demonstrator import canonical_clip

    return {h: canonical_clip(h) for h in (0.1, 0.8)}


def test_trunk_flexion_is_the_project_definition(tying_clips):
    """The trunk flexion of the angles equals the one the calibration fits posture shares from."""
    from site_abs.calibration.fit import clip_posture_series

    clip = tying_clips[0.1]
    trunk, knee = clip_posture_series(clip)
    a = angles_from_clip(clip)
    np.testing.assert_allclose(a.trunk_flexion, trunk, atol=1e-9)
    np.testing.assert_allclose(a.knee_flexion.mean(axis=1), knee, atol=1e-9)


def test_floor_level_tying_scores_higher_than_waist_level(tying_clips):
    """The demonstrator's canonical tie at 0.1 m (a squat) scores higher REBA and RULA over its tie phase
    than the tie at 0.8 m; summaries are JSON-serialisable and their shares add up to 1."""
    means: dict[float, tuple[float, float]] = {}
    for h, clip in tying_clips.items():
        scores = assess_qpos(clip.qpos, clip.meta.fps, TaskFactors(repeated=True)).scores
        t0, t1 = clip.meta.phases["tie"]
        labels = np.where((np.arange(clip.num_frames) >= t0) & (np.arange(clip.num_frames) < t1), "tie", "other")
        groups = summarise_by(scores, labels)
        tie = groups["tie"]
        assert tie.reba.mean is not None and tie.rula.mean is not None
        means[h] = (tie.reba.mean, tie.rula.mean)
        d = json.loads(json.dumps(tie.to_dict(), allow_nan=False))
        assert d["frames"] == t1 - t0
        for part in ("reba", "rula", "owas"):
            assert abs(sum(d[part]["share"].values()) - 1.0) < 1e-9
        assert abs(sum(d["iso11226"]["trunk"].values()) - 1.0) < 1e-9
        assert summarise(scores).frames == clip.num_frames
    assert means[0.1][0] > means[0.8][0] and means[0.1][1] > means[0.8][1]
    assert means[0.1][0] >= 8  # REBA high risk while squatting at floor level


def test_empty_group_summary_is_null():
    s = score_angles(angles_from_qpos(np.repeat(_pose(), 2, axis=0), FPS), FPS)
    d = summarise(s, np.zeros(2, dtype=bool)).to_dict()
    assert d["frames"] == 0 and d["reba"]["mean"] is None and d["owas"]["share"]["AC1"] is None
    json.dumps(d, allow_nan=False)
    with pytest.raises(ConfigError, match="mask"):
        summarise(s, np.zeros(3, dtype=bool))
