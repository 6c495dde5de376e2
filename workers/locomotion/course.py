"""Walking courses: a start pose and a polyline of waypoints, drawn at random for training and evaluation.

A course starts at the origin with a random body heading; its path has 1-4 waypoints (the goal is the
last), a total length in ``length_m`` and turns between segments of up to ``max_turn_rad``. Everything is
drawn from the ``np.random.Generator`` passed in, so a seed gives the same course on every machine.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CourseConfig:
    """How random courses are drawn."""

    length_m: tuple[float, float] = (2.0, 12.0)  # total path length range [m]
    waypoints: tuple[int, int] = (1, 4)  # number of waypoints after the start, inclusive range
    max_turn_rad: float = math.pi  # largest turn between consecutive segments [rad]
    min_segment_m: float = 0.8  # shortest segment [m]
    start_heading_range: float = math.pi  # body heading drawn in ±this about the first segment [rad]
    # Training only: this share of courses is drawn easy (turns and start heading within the two limits
    # below), the rest as above; evaluation draws none (:meth:`evaluation`). 0 keeps the random stream of
    # courses drawn before the field existed.
    easy_share: float = 0.0
    easy_turn_rad: float = math.radians(30.0)  # largest turn of an easy course [rad]
    easy_heading_rad: float = math.radians(20.0)  # start heading of an easy course within ±this [rad]

    def evaluation(self) -> CourseConfig:
        """The distribution evaluations draw from: no easy share."""
        return dataclasses.replace(self, easy_share=0.0)


@dataclass(frozen=True)
class Course:
    """One course: the path's vertices (start first) and the body's start heading."""

    points: np.ndarray  # (K + 1, 2) start then waypoints [m, world]
    start_yaw: float  # body heading at the start [rad]

    @property
    def goal(self) -> np.ndarray:
        """The last waypoint [m]."""
        return self.points[-1]

    @property
    def length(self) -> float:
        """Path length [m]."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    @property
    def turns(self) -> int:
        """Number of interior waypoints (corners)."""
        return len(self.points) - 2


def random_course(rng: np.random.Generator, cfg: CourseConfig | None = None) -> Course:
    """A random course from ``rng`` (see the module docstring)."""
    cfg = cfg or CourseConfig()
    max_turn, heading = cfg.max_turn_rad, cfg.start_heading_range
    if cfg.easy_share > 0.0 and rng.random() < cfg.easy_share:
        max_turn, heading = min(max_turn, cfg.easy_turn_rad), min(heading, cfg.easy_heading_rad)
    k = int(rng.integers(cfg.waypoints[0], cfg.waypoints[1] + 1))
    total = float(rng.uniform(*cfg.length_m))
    k = max(1, min(k, int(total // cfg.min_segment_m)))
    # Segment lengths: a random split of the total with every segment at least min_segment_m.
    spare = total - k * cfg.min_segment_m
    w = rng.dirichlet(np.ones(k))
    seg = cfg.min_segment_m + spare * w
    direction = float(rng.uniform(-math.pi, math.pi))
    pts = [np.zeros(2)]
    for i in range(k):
        if i > 0:
            direction += float(rng.uniform(-max_turn, max_turn))
        pts.append(pts[-1] + seg[i] * np.array([math.cos(direction), math.sin(direction)]))
    first = math.atan2(pts[1][1], pts[1][0])
    start_yaw = first + float(rng.uniform(-heading, heading))
    return Course(np.asarray(pts), wrap_angle(start_yaw))


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-π, π) [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
