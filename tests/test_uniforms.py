"""The block-fetched uniform stream gives exactly the numbers of drawing one value group at a time."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from site_abs.executors import uniforms
from site_abs.executors.uniforms import UniformStream


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["one", "take", "array"]), st.integers(1, 6000)), max_size=30),
       st.integers(0, 2**32 - 1))
def test_stream_equals_draw_by_draw(calls: list[tuple[str, int]], seed: int) -> None:
    direct, stream = np.random.default_rng(seed), UniformStream(np.random.default_rng(seed))
    for kind, n in calls:
        if kind == "one":
            assert stream.one() == float(direct.random())
        elif kind == "take":
            assert stream.take(n) == direct.random(n).tolist()
        else:
            np.testing.assert_array_equal(stream.take_array(n), direct.random(n))


def test_views_are_read_only_and_blocks_refill(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(uniforms, "BLOCK", 8)
    s, ref = UniformStream(np.random.default_rng(1)), np.random.default_rng(1).random(30)
    v = s.take_array(5)
    with pytest.raises(ValueError):
        v[0] = 0.0
    assert s.take(6) == ref[5:11].tolist()  # crosses a block boundary
    np.testing.assert_array_equal(s.take_array(19), ref[11:30])
