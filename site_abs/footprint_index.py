"""Which footprints of a group overlap a given footprint, without scanning the whole group each time.

``predecessor_match: overlapping`` links every area of a top mat to the bottom-mat areas under it.
Scanning the whole group for every area is quadratic: a 100,000-area slab took 136 s to load. This
index buckets the group's footprints on a uniform grid, so a query looks only at the buckets its
footprint covers and then applies the exact test (:func:`site_abs.scenario_generate.overlapping`) to
those candidates. The answer is the same set as the full scan.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from site_abs.scenario_generate import overlapping

#: A footprint covering more cells than this is kept in a list that every query checks.
MAX_CELLS_PER_FOOTPRINT = 64
#: A query covering more cells than this scans the whole group instead.
MAX_QUERY_CELLS = 4096
_PAD = 1e-5  # cell ranges are padded beyond the exact test's 1e-6 tolerance, so no candidate is missed


class FootprintIndex:
    """Grid buckets over footprints ``(x0, y0, x1, y1)`` [m] of the areas ``members``."""

    def __init__(self, footprints: np.ndarray, members: list[int]) -> None:
        self.members = np.asarray(members, dtype=np.int64)
        self.foot = np.asarray(footprints, dtype=np.float64)[self.members] if len(members) else np.zeros((0, 4))
        size = np.maximum(self.foot[:, 2] - self.foot[:, 0], self.foot[:, 3] - self.foot[:, 1])
        self.cell = max(float(np.median(size)), 0.01) if len(size) else 1.0
        self._buckets: dict[tuple[int, int], list[int]] = defaultdict(list)
        self._large: list[int] = []
        for k, (x0, y0, x1, y1) in enumerate(self.foot.tolist()):
            cx0, cy0, cx1, cy1 = self._cells(x0, y0, x1, y1)
            if (cx1 - cx0 + 1) * (cy1 - cy0 + 1) > MAX_CELLS_PER_FOOTPRINT:
                self._large.append(k)
                continue
            for cx in range(cx0, cx1 + 1):
                for cy in range(cy0, cy1 + 1):
                    self._buckets[(cx, cy)].append(k)

    def _cells(self, x0: float, y0: float, x1: float, y1: float) -> tuple[int, int, int, int]:
        c = self.cell
        return (math.floor((x0 - _PAD) / c), math.floor((y0 - _PAD) / c),
                math.floor((x1 + _PAD) / c), math.floor((y1 + _PAD) / c))

    def overlapping(self, footprint: tuple[float, float, float, float]) -> list[int]:
        """Area indices (from ``members``) whose footprints overlap ``footprint``, ascending."""
        if not len(self.members):
            return []
        cx0, cy0, cx1, cy1 = self._cells(*footprint)
        if (cx1 - cx0 + 1) * (cy1 - cy0 + 1) > MAX_QUERY_CELLS:
            cand = np.arange(len(self.members))
        else:
            found = set(self._large)
            for cx in range(cx0, cx1 + 1):
                for cy in range(cy0, cy1 + 1):
                    found.update(self._buckets.get((cx, cy), ()))
            if not found:
                return []
            cand = np.fromiter(sorted(found), dtype=np.int64, count=len(found))
        hit = cand[overlapping(footprint, self.foot[cand])]
        return sorted(int(j) for j in self.members[hit])
