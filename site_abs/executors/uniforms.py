"""Uniform draws from a ``np.random.Generator`` fetched in blocks, for the surrogate's hot path.

``Generator.random`` fills its output from the bit generator one value after the other, so ``random(a)``
followed by ``random(b)`` gives the same numbers as one ``random(a + b)``. :class:`UniformStream` uses
that: it draws blocks of :data:`BLOCK` values and hands them out in order, so a run gets exactly the
numbers it got drawing one task at a time (same seed, same events), without a NumPy call per task.
The generator itself runs ahead of what was handed out; nothing else may draw from it afterwards.
"""

from __future__ import annotations

import numpy as np

#: Values fetched per refill (one NumPy call and one ``tolist`` per block).
BLOCK = 4096


class UniformStream:
    """The values of ``rng.random()`` in draw order, served as Python floats or read-only NumPy views."""

    __slots__ = ("_rng", "_arr", "_list", "_pos")

    def __init__(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._arr = np.empty(0)
        self._list: list[float] = []
        self._pos = 0

    def _refill(self, need: int) -> None:
        rest = self._arr[self._pos:]
        fresh = self._rng.random(max(BLOCK, need - len(rest)))
        arr = np.concatenate([rest, fresh]) if len(rest) else fresh
        arr.flags.writeable = False  # views handed out by take_array stay read-only
        self._arr, self._list, self._pos = arr, arr.tolist(), 0

    def one(self) -> float:
        """The next value."""
        if self._pos >= len(self._list):
            self._refill(1)
        v = self._list[self._pos]
        self._pos += 1
        return v

    def take(self, n: int) -> list[float]:
        """The next ``n`` values as Python floats."""
        if self._pos + n > len(self._list):
            self._refill(n)
        i = self._pos
        self._pos = i + n
        return self._list[i:i + n]

    def take_array(self, n: int) -> np.ndarray:
        """The next ``n`` values as a read-only array view."""
        if self._pos + n > len(self._list):
            self._refill(n)
        i = self._pos
        self._pos = i + n
        return self._arr[i:i + n]
