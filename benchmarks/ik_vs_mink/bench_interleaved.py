"""IK timing with the solvers alternating clip by clip in one process (canonical clips), so drift in machine
speed hits them alike.

    PYTHONPATH=MINK_DIR python benchmarks/ik_vs_mink/bench_interleaved.py \
        [--solvers ours mink_floor_lm] [--heights 0.05 0.8 1.4] [--reps 3] [--out DIR]

Each pass generates every height once per solver; the solver order reverses on odd passes. Prints ms per
clip frame, per solve() call and per iteration, and writes ``DIR/interleaved.json`` (default
``runs/ik_vs_mink``), which ``compare.py`` renders.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass
from pathlib import Path

from run_eval import DEFAULT_OUT, SolveStats, patched_solver, solver_factory
from variants import SOLVERS

from workers.motion.demonstrator import canonical_clip


@dataclass
class Totals:
    """One solver's totals over every clip of every pass."""

    seconds: float = 0.0  # wall time inside solve() [s]
    frames: int = 0  # clip frames [1]
    calls: int = 0  # solve() calls [1]
    iters: int = 0  # solver iterations [1]
    worst_residual_mm: float = 0.0  # worst foot/hand IK residual of any clip [mm]

    @property
    def summary(self) -> dict[str, float]:
        """Per-frame, per-call and per-iteration times [ms] and iterations per call."""
        return {
            "ms_per_frame": 1e3 * self.seconds / self.frames,
            "ms_per_solve": 1e3 * self.seconds / self.calls,
            "ms_per_iter": 1e3 * self.seconds / self.iters,
            "iters_per_solve": self.iters / self.calls,
            "worst_residual_mm": self.worst_residual_mm,
        }


def main(argv: list[str] | None = None) -> None:
    """Alternate the solvers over the heights and passes; print and write the totals."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solvers", nargs="+", choices=SOLVERS, default=["ours", "mink_floor_lm"])
    ap.add_argument("--heights", type=float, nargs="+", default=[0.05, 0.8, 1.4], help="work heights [m]")
    ap.add_argument("--reps", type=int, default=3, help="passes over the heights (order alternating)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    a = ap.parse_args(argv)
    if a.reps < 1:
        ap.error(f"--reps must be >= 1, got {a.reps}")
    stats = SolveStats()
    factories = {n: solver_factory(n, stats) for n in a.solvers}  # exits 2 with the fix when mink is missing
    totals = {n: Totals() for n in a.solvers}
    for rep in range(a.reps):
        for h in a.heights:
            for n in a.solvers if rep % 2 == 0 else a.solvers[::-1]:
                stats.reset()
                with patched_solver(factories[n]):
                    clip = canonical_clip(h)
                t = totals[n]
                t.seconds += stats.seconds
                t.frames += clip.num_frames
                t.calls += stats.calls
                t.iters += stats.iters
                t.worst_residual_mm = max(t.worst_residual_mm, 1e3 * float(clip.meta.extra["ik_max_task_error_m"]))
    for n, t in totals.items():
        s = t.summary
        print(f"{n:14s} IK {s['ms_per_frame']:.2f} ms/frame, {s['ms_per_solve']:.2f} ms/solve, "
              f"{s['ms_per_iter']:.3f} ms/iteration, {s['iters_per_solve']:.2f} iters/solve, "
              f"worst feet/hands IK residual {t.worst_residual_mm:.2f} mm")
    a.out.mkdir(parents=True, exist_ok=True)
    path = a.out / "interleaved.json"
    path.write_text(json.dumps({
        "kind": "ik_vs_mink/interleaved", "heights": a.heights, "reps": a.reps,
        "solvers": {n: {**t.summary, **asdict(t)} for n, t in totals.items()},
    }, indent=1))
    print(f"-> {path}")


if __name__ == "__main__":
    main()
