"""Surrogate against physics on the same scenario and seeds: makespan, ties per worker-hour, conflicts, time use.

    OMP_NUM_THREADS=1 python benchmarks/executor_agreement.py schedules/physics_workday.yaml [-n 5] [--per-run]

Runs the scenario's base variant ``n`` times with each executor (seeds ``seed + r``, the physics executor
as written in the scenario) and prints per metric the two means, the relative difference (surrogate −
physics) / physics, and whether it is within the ±10 % the issues ask for. The surrogate's inputs come from
the physics (calibration.json rollouts, the interference calibration, the workday planner), so this is the
check that it reproduces what the bodies do on sites it was not fitted to.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

from site_abs.executors import make_executor  # noqa: E402
from site_abs.metrics import compute_metrics  # noqa: E402
from site_abs.scenario import load_scenario  # noqa: E402
from site_abs.sim import simulate  # noqa: E402

METRICS = (
    ("makespan [s]", lambda m: m["makespan_s"]),
    ("ties per worker-hour", lambda m: m["ties_per_worker_hour"]),
    ("conflicts", lambda m: float(m["conflicts"]["count"])),
    ("direct work share", lambda m: m["time_use"]["shares"]["direct"] if "time_use" in m else None),
    ("support work share", lambda m: m["time_use"]["shares"]["support"] if "time_use" in m else None),
    ("mean REBA", lambda m: m["posture"].get("mean_reba")),
)


def run(path: Path, executor: str, n: int) -> tuple[list[dict[str, Any]], float]:
    sc = load_scenario(path)
    out = []
    t0 = time.perf_counter()
    for r in range(n):
        s = replace(sc, seed=sc.seed + r, executor=executor)
        out.append(compute_metrics(simulate(s, make_executor(executor))))
    return out, time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", type=Path)
    ap.add_argument("-n", "--replications", type=int, default=5)
    ap.add_argument("--per-run", action="store_true", help="also each replication's makespan and incidents")
    args = ap.parse_args()
    phys, tp = run(args.scenario, "physics", args.replications)
    surr, ts = run(args.scenario, "surrogate", args.replications)
    print(f"{args.scenario}: {args.replications} replications each; physics {tp:.1f} s, surrogate {ts:.1f} s wall")
    if args.per_run:
        for r, (a, b) in enumerate(zip(phys, surr, strict=True)):
            print(f"  replication {r}: makespan physics {a['makespan_s']:.1f} s ({a['incidents']['count']} incidents, "
                  f"{a['incidents']['lost_s']:.1f} s lost), surrogate {b['makespan_s']:.1f} s "
                  f"({b['incidents']['count']} incidents)")
    print("| metric | physics mean | surrogate mean | difference | within 10 % |\n|---|---|---|---|---|")
    for name, get in METRICS:
        a = [get(m) for m in phys]
        b = [get(m) for m in surr]
        if any(v is None for v in a + b):
            print(f"| {name} | — | — | — | (not in both) |")
            continue
        pa, sb = statistics.fmean(a), statistics.fmean(b)
        rel = (sb - pa) / pa if pa else float("nan")
        print(f"| {name} | {pa:.3f} | {sb:.3f} | {rel * 100:+.1f} % | {'yes' if abs(rel) <= 0.10 else 'no'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
