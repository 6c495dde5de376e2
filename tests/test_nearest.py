"""The compiled nearest-area index picks the exact minimum of (squared distance, index), like a full scan."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from site_abs._nearest import NearestIndex
from site_abs.dispatch import Nearest
from site_abs.scenario import AreaSpec

coords = st.floats(-50.0, 50.0, allow_nan=False)


def _areas(points: list[tuple[float, float]]) -> list[AreaSpec]:
    return [AreaSpec(f"a{i}", x, y, 0.1, 1, "slab", "", i, (), (), (x, y, x, y)) for i, (x, y) in enumerate(points)]


@settings(max_examples=80, deadline=None, database=None)
@given(st.lists(st.tuples(coords, coords), min_size=1, max_size=300),
       st.lists(st.tuples(st.sampled_from(["add", "pick"]), st.integers(0, 10**6), coords, coords), max_size=400))
def test_picks_equal_a_full_scan(points: list[tuple[float, float]], ops) -> None:
    rule = Nearest(_areas(points), [0] * len(points))
    released: set[int] = set()
    for op, k, x, y in ops:
        if op == "add":
            i = k % len(points)
            if i not in released:
                rule.add(i)
                released.add(i)
            continue
        # query points anywhere, also far outside the grid
        qx, qy = x * 3.0, y * 3.0
        want = min(released, key=lambda i: rule.rank(i, qx, qy)) if released else None
        assert rule.pick(qx, qy) == want
        released.discard(want)  # type: ignore[arg-type]
        assert len(rule) == len(released)


def test_ties_go_to_the_lower_index_and_misuse_is_refused() -> None:
    rule = Nearest(_areas([(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (5.0, 5.0)]), [0] * 4)
    for i in (3, 2, 1, 0):
        rule.add(i)
    assert [rule.pick(0.0, 0.0) for _ in range(4)] == [0, 1, 2, 3]  # three at distance 1: by index
    assert rule.pick(0.0, 0.0) is None
    rule.add(1)
    with pytest.raises(ValueError, match="already released"):
        rule.add(1)
    with pytest.raises(IndexError):
        rule.add(9)
    with pytest.raises(ValueError):
        NearestIndex([0.0], [0.0, 1.0], 0.0, 0.0, 1.0, 1, 1)
