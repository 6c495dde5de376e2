"""One IK solver over work heights: demonstrator clips → ``validate_clip`` → one JSON record.

    PYTHONPATH=MINK_DIR python benchmarks/ik_vs_mink/run_eval.py --solver ours|mink|mink_floor_lm|... \
        [--heights 0.05 0.8 ...] [--seeded N [--base-seed 0]] [--out DIR] [--name NAME]

Without ``--seeded`` the clips are the canonical ones (``canonical_clip``); with ``--seeded N`` they are
the N varied clips per height that ``site-abs demos --seed BASE`` draws (``generate_clip`` with
``clip_seed(BASE, height, i)``). The solver is swapped by rebinding the name ``IKSolver`` in
``workers.motion.demonstrator.frames`` (the only place ``DemoMotion`` gets its solver from), in this
process only. Writes ``DIR/NAME.json`` (default ``runs/ik_vs_mink/{canonical|seededN}_SOLVER.json``) and
the clips' hinge angles, ``DIR/clips_NAME/*.npy`` (T, NUM_JOINTS), for ``compare.py``.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib
import importlib.metadata
import json
import platform
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, NoReturn, Protocol

import mujoco
import numpy as np
from variants import SOLVERS, VARIANTS

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:  # this checkout's workers/ and site_abs/, whatever the venv has installed
    sys.path.insert(0, str(ROOT))

import workers.motion.demonstrator.frames as frames  # noqa: E402
from workers.body import BodyIndex  # noqa: E402
from workers.motion import Clip, validate_clip  # noqa: E402
from workers.motion.demonstrator import MAX_WORK_HEIGHT, MIN_WORK_HEIGHT, canonical_clip, generate_clip  # noqa: E402
from workers.motion.ik import IKConfig, IKResult, IKSolver, Task  # noqa: E402

DEFAULT_OUT = ROOT / "runs" / "ik_vs_mink"
HEIGHTS = (0.05, 0.1, 0.3, 0.5, 0.8, 1.0, 1.2, 1.4, 1.5, 1.6)  # the report's work heights [m]
MINK_PINS = "mink==1.3.0 qpsolvers==4.13.0 daqp==0.11.0"
RECORD_KIND = "ik_vs_mink/run"


class Solver(Protocol):
    """What ``DemoMotion`` calls on its solver."""

    def solve(self, data: mujoco.MjData, tasks: list[Task]) -> IKResult: ...


SolverFactory = Callable[[mujoco.MjModel, BodyIndex, IKConfig], Solver]
"""``IKSolver``'s constructor signature, as ``DemoMotion`` calls it."""


@functools.cache
def require_mink(qp_solver: str) -> dict[str, str]:
    """Versions of mink and its QP stack; exits with status 2 and the fix when they cannot be imported."""
    try:
        importlib.import_module("mink")
        qpsolvers = importlib.import_module("qpsolvers")
    except ImportError as exc:
        _die(f"mink is not importable ({type(exc).__name__}: {exc}).")
    if qp_solver not in qpsolvers.available_solvers:
        _die(f"the QP backend {qp_solver!r} is not available (have: {', '.join(qpsolvers.available_solvers) or 'none'}).")
    versions = {n: _version(n) for n in ("mink", "qpsolvers", qp_solver)}
    if versions["mink"] != "1.3.0":
        print(f"warning: mink {versions['mink']} is importable; the README's numbers are from mink 1.3.0", file=sys.stderr)
    return versions


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _die(problem: str) -> NoReturn:
    print(
        f"error: {problem}\n  The mink solvers need mink 1.3.0, kept out of the project's venv:\n"
        f"    pip install --target DIR {MINK_PINS} --no-deps\n"
        f"  then run with PYTHONPATH=DIR (see benchmarks/ik_vs_mink/README.md).",
        file=sys.stderr,
    )
    raise SystemExit(2)


@dataclass
class SolveStats:
    """Running totals of the ``solve()`` calls of one clip (reset per clip)."""

    calls: int = 0  # solve() calls [1]
    iters: int = 0  # solver iterations over those calls [1]
    seconds: float = 0.0  # wall time inside solve() [s]

    def reset(self) -> None:
        """Zero the totals."""
        self.calls, self.iters, self.seconds = 0, 0, 0.0


class TimedSolver:
    """Wraps a solver and adds every ``solve()`` call's wall time and iterations to ``stats``."""

    def __init__(self, inner: Solver, stats: SolveStats) -> None:
        self.inner, self.stats = inner, stats

    def solve(self, data: mujoco.MjData, tasks: list[Task]) -> IKResult:
        """The inner solver's ``solve``, timed."""
        t0 = time.perf_counter()
        res = self.inner.solve(data, tasks)
        self.stats.seconds += time.perf_counter() - t0
        self.stats.calls += 1
        self.stats.iters += res.iterations
        return res


def solver_factory(name: str, stats: SolveStats, qp_solver: str = "daqp") -> SolverFactory:
    """A timed ``IKSolver``-like constructor for ``name`` (one of ``SOLVERS``); imports mink if needed."""
    if name not in SOLVERS:
        raise ValueError(f"unknown solver {name!r}; choose one of {', '.join(SOLVERS)}")
    inner: SolverFactory = IKSolver if name == "ours" else _mink_factory(name, qp_solver)

    def make(model: mujoco.MjModel, idx: BodyIndex, config: IKConfig) -> Solver:
        return TimedSolver(inner(model, idx, config), stats)

    return make


def _mink_factory(name: str, qp_solver: str) -> SolverFactory:
    require_mink(qp_solver)
    from mink_ik import MinkSolver  # only here: it imports mink

    variant = replace(VARIANTS[name], qp_solver=qp_solver)

    def make(model: mujoco.MjModel, idx: BodyIndex, config: IKConfig) -> Solver:
        return MinkSolver(model, idx, config, variant)

    return make


@contextlib.contextmanager
def patched_solver(factory: SolverFactory) -> Iterator[None]:
    """Make ``DemoMotion`` build its solver with ``factory`` inside the block (it looks the name up per clip)."""
    original = frames.IKSolver
    vars(frames)["IKSolver"] = factory
    try:
        yield
    finally:
        vars(frames)["IKSolver"] = original


@dataclass(frozen=True)
class ClipRow:
    """One clip: the IK cost of making it and its validation (NaN / empty where generation failed)."""

    height: float  # work height [m]
    seed: int | None  # generate_clip seed; None: the canonical clip
    gen_s: float  # wall time to generate the clip [s]
    ik_s: float  # of which inside solve() [s]
    calls: int  # solve() calls (one per frame, plus retries) [1]
    iters: int  # solver iterations over those calls [1]
    error: str | None = None  # the exception the generation raised; None: it finished
    posture: str = ""  # the clip's posture (squat, stoop, waist, upright)
    frames: int = 0  # clip frames [1]
    ik_max_task_error_m: float = float("nan")  # worst foot/hand IK residual over the frames [m]
    hand_error: float = float("nan")  # max hand-to-tie-point distance in the tie phase [m]
    hand_error_mean: float = float("nan")  # mean of the same [m]
    foot_slip: float = float("nan")  # max horizontal foot travel in stance [m]
    penetration: float = float("nan")  # max geom depth below the floor [m]
    joint_violations: int = 0  # (frame, joint) entries outside the joint ranges [1]
    joint_acc: float = float("nan")  # max |hinge acceleration| [rad/s²]
    com_margin: float = float("nan")  # min COM distance inside the support polygon [m]
    zmp_margin: float = float("nan")  # min ZMP distance inside the support polygon [m]
    ok: bool = False  # validate_clip passed
    reasons: tuple[str, ...] = ()  # failed checks (or the error)

    @property
    def ik_ms_per_frame(self) -> float:
        """IK wall time per clip frame [ms]."""
        return 1e3 * self.ik_s / self.frames if self.frames else float("nan")

    @staticmethod
    def from_dict(d: dict[str, Any]) -> ClipRow:
        """Inverse of ``asdict`` after a JSON round trip."""
        return ClipRow(**{**d, "reasons": tuple(d.get("reasons", ()))})


@dataclass(frozen=True)
class RunRecord:
    """One run of ``run_eval.py``: one solver over one clip set."""

    name: str  # file stem under --out
    solver: str  # one of SOLVERS
    variant: dict[str, Any] | None  # the MinkVariant's fields; None for ours
    clips: str  # "canonical" or "seeded"
    per_height: int  # varied clips per height (0: canonical) [1]
    base_seed: int  # site-abs demos --seed the varied clips come from
    heights: tuple[float, ...]  # work heights [m]
    versions: dict[str, str]  # package versions and the platform
    rows: tuple[ClipRow, ...] = field(default=())
    kind: str = RECORD_KIND

    @property
    def clip_set(self) -> str:
        """Label of the clip set; runs with the same label ran the same clips."""
        return "canonical" if self.per_height == 0 else f"seeded{self.per_height} (base seed {self.base_seed})"

    def save(self, path: Path) -> None:
        """Write the record as JSON."""
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(self), indent=1))

    @staticmethod
    def load(path: Path) -> RunRecord:
        """Read a record written by :meth:`save`."""
        d = json.loads(path.read_text())
        if d.get("kind") != RECORD_KIND:
            raise ValueError(f"{path} is not a run_eval.py record (kind {d.get('kind')!r}, expected {RECORD_KIND!r})")
        rows = tuple(ClipRow.from_dict(r) for r in d.pop("rows"))
        return RunRecord(**{**d, "heights": tuple(d["heights"]), "rows": rows})


def run_clip(height: float, seed: int | None, stats: SolveStats) -> tuple[ClipRow, Clip | None]:
    """Generate and validate one clip with the patched-in solver; a solver that raises is a result."""
    stats.reset()
    t0 = time.perf_counter()
    try:
        clip = canonical_clip(height) if seed is None else generate_clip(height, np.random.default_rng(seed), seed=seed)
    except Exception as exc:  # noqa: BLE001 - a failing solver is a result
        err = f"{type(exc).__name__}: {exc}"
        row = ClipRow(height, seed, time.perf_counter() - t0, stats.seconds, stats.calls, stats.iters,
                      error=err, reasons=(err,))
        return row, None
    gen_s = time.perf_counter() - t0
    v = validate_clip(clip)
    row = ClipRow(
        height, seed, gen_s, stats.seconds, stats.calls, stats.iters, posture=clip.meta.posture,
        frames=clip.num_frames, ik_max_task_error_m=float(clip.meta.extra["ik_max_task_error_m"]),
        hand_error=v.hand_error, hand_error_mean=v.hand_error_mean, foot_slip=v.foot_slip,
        penetration=v.penetration, joint_violations=v.joint_violations, joint_acc=v.joint_acc,
        com_margin=v.com_margin, zmp_margin=v.zmp_margin, ok=v.ok, reasons=tuple(v.reasons),
    )
    return row, clip


def _line(solver: str, r: ClipRow) -> str:
    if r.error is not None:
        return f"{solver:13s} h={r.height:.2f} ERROR {r.error}"
    verdict = "ok" if r.ok else "FAIL " + "; ".join(r.reasons)
    return (
        f"{solver:13s} h={r.height:.2f} {r.posture:7s} frames {r.frames} gen {r.gen_s:5.1f}s "
        f"ik {r.ik_ms_per_frame:.2f} ms/frame | hand {100 * r.hand_error:.2f} slip {100 * r.foot_slip:.2f} "
        f"pen {100 * r.penetration:.2f} lim {r.joint_violations} acc {r.joint_acc:.1f} "
        f"COM {100 * r.com_margin:.2f} cm | {verdict}"
    )


def _args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solver", required=True, choices=SOLVERS, help="ours, or a mink variant (variants.py)")
    ap.add_argument("--heights", type=float, nargs="+", default=list(HEIGHTS), help="work heights [m]")
    ap.add_argument("--seeded", type=int, default=0, metavar="N",
                    help="N varied clips per height (the seeds `site-abs demos --seed BASE` uses); 0: canonical")
    ap.add_argument("--base-seed", type=int, default=0, metavar="BASE", help="base seed of --seeded clips")
    ap.add_argument("--qp", default="daqp", help="qpsolvers backend for mink (default daqp)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    ap.add_argument("--name", help="record name (default {canonical|seededN}_SOLVER)")
    a = ap.parse_args(argv)
    bad = [h for h in a.heights if not MIN_WORK_HEIGHT - 1e-9 <= h <= MAX_WORK_HEIGHT + 1e-9]
    if bad:
        ap.error(f"--heights {bad} outside the demonstrator's range [{MIN_WORK_HEIGHT}, {MAX_WORK_HEIGHT}] m")
    if a.seeded < 0:
        ap.error(f"--seeded must be >= 0 (0: canonical clips), got {a.seeded}")
    return a


def main(argv: list[str] | None = None) -> None:
    """Run one solver over the heights and write the record and the clips."""
    a = _args(argv)
    from site_abs.commands.demos import clip_seed  # the seeds `site-abs demos --seed BASE` uses

    stats = SolveStats()
    factory = solver_factory(a.solver, stats, a.qp)  # exits 2 with the fix when mink is missing
    versions = {n: _version(n) for n in ("mujoco", "numpy")}
    if a.solver != "ours":
        versions |= require_mink(a.qp)
    versions["platform"] = platform.platform()
    name = a.name or f"{'canonical' if a.seeded == 0 else f'seeded{a.seeded}'}_{a.solver}"
    jobs = [(h, None) for h in a.heights] if a.seeded == 0 else [
        (h, clip_seed(a.base_seed, h, i)) for h in a.heights for i in range(a.seeded)
    ]
    clip_dir = a.out / f"clips_{name}"
    clip_dir.mkdir(parents=True, exist_ok=True)
    rows: list[ClipRow] = []
    with patched_solver(factory):
        for h, seed in jobs:
            row, clip = run_clip(h, seed, stats)
            rows.append(row)
            print(_line(a.solver, row), flush=True)
            if clip is not None:
                np.save(clip_dir / f"h{h:.2f}_{'canonical' if seed is None else f's{seed}'}.npy", clip.joints)
    variant = None if a.solver == "ours" else {**asdict(VARIANTS[a.solver]), "qp_solver": a.qp}
    record = RunRecord(name, a.solver, variant, "canonical" if a.seeded == 0 else "seeded", a.seeded,
                       a.base_seed, tuple(a.heights), versions, tuple(rows))
    record.save(a.out / f"{name}.json")
    ok = sum(r.ok for r in rows)
    print(f"{a.solver}: {ok}/{len(rows)} clips ok -> {a.out / f'{name}.json'}")


if __name__ == "__main__":
    main()
