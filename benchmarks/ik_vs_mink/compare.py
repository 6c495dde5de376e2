"""Markdown tables from ``run_eval.py`` records: per height, per run, and how close the clips are to ours.

    python benchmarks/ik_vs_mink/compare.py [RESULTS ...] [--md OUT.md]

RESULTS are record JSONs or folders of them (default ``runs/ik_vs_mink``). Runs over the same clip set
(canonical, or seeded N from one base seed) share a block; a run is labelled by its record name without
the clip-set prefix. The closeness line compares each run's saved hinge angles with the first ``ours``
run of the block, clip by clip. An ``interleaved.json`` from ``bench_interleaved.py`` in a folder adds
its timing table. Needs no mink.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from run_eval import DEFAULT_OUT, ClipRow, RunRecord
from variants import SOLVERS

INTERLEAVED_KIND = "ik_vs_mink/interleaved"


@dataclass(frozen=True)
class LoadedRun:
    """A record and where it was read from (its clips lie in ``clips_NAME/`` beside it)."""

    path: Path
    record: RunRecord

    @property
    def label(self) -> str:
        """Record name without the clip-set prefix, e.g. ``ours`` or ``mink_floor_lm_rep2``."""
        name, rec = self.record.name, self.record
        prefix = "canonical_" if rec.per_height == 0 else f"seeded{rec.per_height}_"
        return name.removeprefix(prefix)

    @property
    def clip_dir(self) -> Path:
        """Folder of the run's (T, NUM_JOINTS) hinge-angle arrays."""
        return self.path.parent / f"clips_{self.record.name}"


def _cm(x: float) -> str:
    return "nan" if math.isnan(x) else f"{100 * x:.2f}"


def _agg(values: Iterable[float], fn: Callable[[list[float]], float]) -> float:
    """``fn`` over the finite values (NaN: none), so failed clips and clips without a tie phase drop out."""
    vs = [float(v) for v in values if not math.isnan(float(v))]
    return fn(vs) if vs else float("nan")


def _ms_per_frame(rows: list[ClipRow]) -> float:
    frames = sum(r.frames for r in rows)
    return 1e3 * sum(r.ik_s for r in rows) / frames if frames else float("nan")


def _metrics(rows: list[ClipRow]) -> list[str]:
    """hand max, slip max, pen max, COM min [cm], limit violations, acc max, ok/total."""
    done = [r for r in rows if r.error is None]
    return [
        _cm(_agg((r.hand_error for r in done), max)), _cm(_agg((r.foot_slip for r in done), max)),
        _cm(_agg((r.penetration for r in done), max)), _cm(_agg((r.com_margin for r in done), min)),
        str(sum(r.joint_violations for r in done)), f"{_agg((r.joint_acc for r in done), max):.1f}",
        f"{sum(r.ok for r in rows)}/{len(rows)}",
    ]


def _row(cells: Iterable[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def per_height_table(runs: list[LoadedRun]) -> list[str]:
    """One line per (height, run)."""
    head = ["height", "posture", "solver", "hand max [cm]", "slip max [cm]", "pen max [cm]", "COM min [cm]",
            "lim viol", "acc max [rad/s²]", "ok/total", "IK ms/frame"]
    out = [_row(head), _row(["---"] * len(head))]
    for h in sorted({r.height for run in runs for r in run.record.rows}):
        for run in runs:
            rows = [r for r in run.record.rows if r.height == h]
            if not rows:
                continue
            posture = ",".join(sorted({r.posture for r in rows if r.posture})) or "error"
            out.append(_row([f"{h:.2f}", posture, run.label, *_metrics(rows), f"{_ms_per_frame(rows):.2f}"]))
    return out


def summary_table(runs: list[LoadedRun]) -> list[str]:
    """One line per run over all its clips."""
    head = ["solver", "ok/total", "worst hand [cm]", "worst slip [cm]", "worst pen [cm]", "min COM [cm]",
            "lim viol", "max acc", "iters/solve", "IK s", "frames", "IK ms/frame"]
    out = [_row(head), _row(["---"] * len(head))]
    for run in runs:
        rows = list(run.record.rows)
        m = _metrics(rows)
        calls = sum(r.calls for r in rows)
        iters = f"{sum(r.iters for r in rows) / calls:.2f}" if calls else "nan"
        out.append(_row([run.label, m[6], *m[:6], iters, f"{sum(r.ik_s for r in rows):.1f}",
                         str(sum(r.frames for r in rows)), f"{_ms_per_frame(rows):.2f}"]))
    return out


def closeness_lines(runs: list[LoadedRun]) -> list[str]:
    """max |q_run − q_ours| over frames and hinges, per clip: median and max over the clips both have."""
    refs = [run for run in runs if run.record.solver == "ours"]
    if not refs:
        return []
    ref, out = refs[0], []
    for run in runs:
        if run is ref or not run.clip_dir.is_dir():
            continue
        d = [float(np.max(np.abs(np.load(f) - np.load(run.clip_dir / f.name))))
             for f in sorted(ref.clip_dir.glob("*.npy")) if (run.clip_dir / f.name).exists()]
        if d:
            out.append(f"- {run.label} vs {ref.label}: median {np.median(d):.2e}, max {np.max(d):.2e} "
                       f"over {len(d)} clips")
    return out


def interleaved_table(path: Path) -> list[str]:
    """The timing table of a ``bench_interleaved.py`` result."""
    d = json.loads(path.read_text())
    out = [f"### Interleaved timing ({path.name}: heights {d['heights']}, {d['reps']} passes, order alternating)",
           "", _row(["solver", "IK ms/frame", "ms/solve", "ms/iteration", "iters/solve"]), _row(["---"] * 5)]
    for name, s in d["solvers"].items():
        out.append(_row([name, f"{s['ms_per_frame']:.2f}", f"{s['ms_per_solve']:.2f}",
                         f"{s['ms_per_iter']:.3f}", f"{s['iters_per_solve']:.2f}"]))
    return out


def _order(run: LoadedRun) -> tuple[int, str]:
    s = run.record.solver
    return (SOLVERS.index(s) if s in SOLVERS else len(SOLVERS), run.record.name)


def load(paths: list[Path]) -> tuple[list[LoadedRun], list[Path]]:
    """The run records under ``paths`` (files or folders) and any interleaved-timing files."""
    runs: list[LoadedRun] = []
    timings: list[Path] = []
    for p in paths:
        for f in sorted(p.glob("*.json")) if p.is_dir() else [p]:
            kind = json.loads(f.read_text()).get("kind")
            if kind == INTERLEAVED_KIND:
                timings.append(f)
            else:
                runs.append(LoadedRun(f, RunRecord.load(f)))  # raises, naming the file, if not a record
    return runs, timings


def report(runs: list[LoadedRun], timings: list[Path]) -> str:
    """All tables, one block per clip set (canonical first)."""
    groups: dict[str, list[LoadedRun]] = {}
    for run in sorted(runs, key=lambda r: (r.record.per_height, r.record.base_seed)):
        groups.setdefault(run.record.clip_set, []).append(run)
    out: list[str] = []
    for clip_set, group in groups.items():
        group.sort(key=_order)
        out += [f"### Clips: {clip_set}", "", *per_height_table(group), "", *summary_table(group), ""]
        close = closeness_lines(group)
        if close:
            out += ["max |q_solver − q_ours| over frames and hinges, per clip [rad]:", "", *close, ""]
    for t in timings:
        out += [*interleaved_table(t), ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    """Print (and optionally write) the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="*", type=Path, default=[DEFAULT_OUT],
                    help=f"record JSONs or folders (default {DEFAULT_OUT})")
    ap.add_argument("--md", type=Path, help="also write the tables to this markdown file")
    a = ap.parse_args(argv)
    missing = [str(p) for p in a.results if not p.exists()]
    if missing:
        ap.error(f"no such file or folder: {', '.join(missing)}; run run_eval.py --out DIR first")
    try:
        runs, timings = load(a.results)
    except (ValueError, TypeError, KeyError, json.JSONDecodeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from exc
    if not runs and not timings:
        ap.error(f"no run_eval.py records in {', '.join(map(str, a.results))}; run run_eval.py --out DIR first")
    text = report(runs, timings)
    print(text)
    if a.md is not None:
        a.md.parent.mkdir(parents=True, exist_ok=True)
        a.md.write_text(text + "\n")


if __name__ == "__main__":
    main()
