"""Scenario parts from the validated pydantic models: site, crew, calendar, work areas, with their checks.

Each function turns one part of a :class:`~site_abs.scenario.models.ScenarioModel` into the frozen specs a
:class:`~site_abs.scenario.build.Scenario` holds, raising one :class:`ScenarioError` (through the
:class:`~site_abs.scenario.check.Locator`) naming the file, line and field, what was expected and the fix.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from site_abs.calibration import load_calibration
from site_abs.crew import WORKER_AREA_KINDS, ToolSpec, WorkerSpec, expand_workers
from site_abs.limits import (
    MAX_AREAS,
    MAX_OBSTACLES,
    MAX_PHYSICS_WORKERS,
    MAX_TIES,
    MAX_VARIANTS,
    MAX_WORKERS,
    grid_tie_points,
)
from site_abs.scenario.calendar import CalendarSpec, ShiftSpec
from site_abs.scenario.check import Locator, resolve_skill
from site_abs.scenario.generate import AreaDraft, explicit_area, generate_grid, generate_wall
from site_abs.scenario.models import (
    CalendarModel,
    ExplicitAreaModel,
    ScenarioModel,
    SlabGenModel,
    WallGenModel,
    clock_seconds,
)
from site_abs.scenario.yaml_doc import FieldPath
from site_abs.site import Obstacle, SiteSpec, obstacles_from_geometry
from workers.errors import ConfigError, ModelFileError


def _works(kind: str, works: Sequence[str] | None, loc: Locator, path: FieldPath) -> tuple[str, ...] | None:
    """The area kinds a crew entry takes; a robot takes no more than its kind allows."""
    if works is None:
        return None
    allowed = WORKER_AREA_KINDS.get(kind)
    extra = sorted(set(works) - set(allowed)) if allowed is not None else []
    if extra:
        raise loc.error(f"a {kind} cannot work {extra}", path, options=allowed,
                        fix=f"a {kind} takes only {list(allowed or ())}; give that work to a humanoid")
    return tuple(dict.fromkeys(works))


def check_capabilities(crew: tuple[WorkerSpec, ...], drafts: list[AreaDraft], loc: Locator) -> None:
    """Every area kind needs a worker who can work it (a robot places spacers only)."""
    first: dict[str, AreaDraft] = {}
    for d in drafts:
        first.setdefault(d.kind, d)
    for d in first.values():
        if not any(w.can_work(d.kind) for w in crew):
            raise loc.error(f"no worker in the crew can work area '{d.id}' of kind '{d.kind}'",
                            ("work_areas", d.entry), expected="a humanoid (every kind) or a robot for kind spacers",
                            fix="add a worker who can do it, or change the area's kind")


def _validated_ranges(skill_dir: Path) -> list[tuple[float, float]] | None:
    """The (lo, hi) runs [m] where the skill's own evaluation passed (``metrics.json`` → ``validated_ranges``,
    written by ``site-abs eval`` since session 11; evaluations before it state only ``validated_range``, the
    longest run); None when its evaluation states none (older evaluations, robot skills)."""
    from workers import safe_read

    path = skill_dir / "metrics.json"
    if not path.is_file():
        return None
    m = safe_read.read_json(path, root=skill_dir, error=ModelFileError)
    if not isinstance(m, dict):
        return None
    vr = m.get("validated_range")
    runs = m.get("validated_ranges")
    field = "validated_ranges" if isinstance(runs, list) and runs else "validated_range"
    items = runs if field == "validated_ranges" else ([vr] if isinstance(vr, dict) else [])
    if not items:
        return None
    try:
        return [(float(r["lo_m"]), float(r["hi_m"])) for r in items]
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"{path}: {field} must hold lo_m and hi_m [m] ({exc}); re-run `site-abs eval "
                             f"{skill_dir} --update-card`") from exc


def check_skill_heights(crew: tuple[WorkerSpec, ...], drafts: list[AreaDraft]) -> tuple[str, ...]:
    """Areas outside the validated range of every worker who can take them (issue #15: a skill is trusted
    only where its own evaluation passed). One message per area kind and skill, naming the first such
    area, the count, the range and the fix; the physics executor refuses them, the surrogate flags them."""
    ranges = {w.skill_dir: _validated_ranges(w.skill_dir) for w in crew}
    able_of: dict[str, list[tuple[float, float]] | None] = {}
    for kind in sorted({d.kind for d in drafts}):  # who can take each kind, and the ranges they bring
        stated = [ranges[w.skill_dir] for w in crew if w.can_work(kind)]
        known = [r for rs in stated if rs is not None for r in rs]
        able_of[kind] = known if stated and all(rs is not None for rs in stated) else None
    ok: dict[tuple[str, float], bool] = {}
    outside: dict[str, list[AreaDraft]] = {}
    for d in drafts:
        rs = able_of[d.kind]
        if rs is None:
            continue  # no stated range to hold the area to (check_capabilities reports "nobody can")
        key = (d.kind, d.height_m)
        if key not in ok:
            ok[key] = any(lo - 1e-9 <= d.height_m <= hi + 1e-9 for lo, hi in rs)
        if not ok[key]:
            outside.setdefault(d.kind, []).append(d)
    out = []
    for kind, ds in outside.items():
        w = next(w for w in crew if w.can_work(kind))
        spans = ", ".join(f"{lo:.2f}-{hi:.2f}" for lo, hi in ranges[w.skill_dir] or [(math.nan, math.nan)])
        d = ds[0]
        more = f" (and {len(ds) - 1} more {kind} areas)" if len(ds) > 1 else ""
        out.append(f"work_areas[{d.entry}]: area '{d.id}' at height {d.height_m:.3f} m{more} lies outside where "
                   f"skill '{w.skill_dir.name}' passed its own evaluation ({spans} m, "
                   f"{w.skill_dir / 'metrics.json'}: validated_ranges); fix: change the height, give the crew a "
                   f"skill validated there, or evaluate it there (`site-abs eval {w.skill_dir} --heights "
                   f"{d.height_m:.2f} --out DIR`)")
    return tuple(out)


def check_what_if(m: ScenarioModel, loc: Locator) -> None:
    if len(m.what_if) > MAX_VARIANTS:
        raise loc.error(f"{len(m.what_if)} what-if variants exceed the limit of {MAX_VARIANTS}", ("what_if",),
                        fix="keep the variants you compare; sweep a grid with `site-abs sweep --vary` instead")
    for name, changes in m.what_if.items():
        if not changes:
            raise loc.error(f"what-if variant '{name}' names no field to change", ("what_if", name),
                            expected="one or more `dotted.field: value` entries, e.g. crew.workers[0].count: 6",
                            fix="add the fields it changes, or remove the variant")


def site_from_model(m: ScenarioModel, base_dir: Path, loc: Locator) -> SiteSpec:
    obstacles: list[Obstacle] = []
    seen: set[str] = set()
    if len(m.site.obstacles) > MAX_OBSTACLES:
        raise loc.error(f"{len(m.site.obstacles)} obstacles exceed the limit of {MAX_OBSTACLES}", ("site", "obstacles"),
                        fix="merge neighbouring boxes into larger ones (a walk only needs their outline), or split "
                            "the site into several scenarios (site_abs/limits.py lists the limits)")
    for i, o in enumerate(m.site.obstacles):
        if o.id in seen:
            raise loc.error(f"duplicate obstacle id '{o.id}'", ("site", "obstacles", i, "id"), fix="rename one")
        seen.add(o.id)
        x0, y0, x1, y1 = (float(v) for v in o.box)
        obstacles.append(Obstacle(o.id, x0, y0, x1, y1))
    g = m.site.geometry
    if g is not None:
        try:
            obstacles += obstacles_from_geometry(base_dir / g.file, g.scale, g.up, g.min_height,
                                                 (float(g.offset[0]), float(g.offset[1])))
        except ConfigError as exc:
            raise loc.error(str(exc), ("site", "geometry", "file"),
                            expected="an OBJ, STL or GLB file, relative to the scenario file") from exc
        if len(obstacles) > MAX_OBSTACLES:
            raise loc.error(f"{len(m.site.obstacles)} obstacles and {len(obstacles) - len(m.site.obstacles)} geometry "
                            f"parts exceed the limit of {MAX_OBSTACLES} obstacles", ("site", "geometry", "file"),
                            fix="merge small parts into larger blocks, or raise geometry.min_height to skip low ones")
    b = tuple(float(v) for v in m.site.bounds)
    entrance = (b[0], b[1]) if m.site.entrance is None else (float(m.site.entrance[0]), float(m.site.entrance[1]))
    return SiteSpec(bounds=b, entrance=entrance, clearance_m=float(m.site.clearance),  # type: ignore[arg-type]
                    obstacles=tuple(obstacles))


def crew_from_model(m: ScenarioModel, tools: dict[str, ToolSpec], base_dir: Path, loc: Locator) -> tuple[WorkerSpec, ...]:
    entries: list[tuple[str, int, str, Path, ToolSpec]] = []
    works: list[tuple[str, ...] | None] = []
    checked: set[Path] = set()
    for i, w in enumerate(m.crew.workers):
        if w.tool not in tools:
            raise loc.error(f"unknown tool '{w.tool}'", ("crew", "workers", i, "tool"), options=sorted(tools),
                            fix="use a built-in tool or define it under tools:")
        if m.executor == "physics" and w.kind != "humanoid":
            raise loc.error(f"the physics executor simulates humanoid workers only, '{w.id}' is a {w.kind}",
                            ("crew", "workers", i, "kind"), fix="use executor: surrogate for robot workers")
        skill = resolve_skill(w.skill, base_dir)
        if skill is None:
            raise loc.error(f"skill model folder '{w.skill}' not found", ("crew", "workers", i, "skill"),
                            expected="a folder (relative to the scenario file or one of its parent folders)",
                            fix="train or calibrate the skill first, or correct the path")
        if m.executor == "physics" and not (skill / "policy.safetensors").is_file():
            raise loc.error(f"skill folder '{w.skill}' holds no trained policy (policy.safetensors)",
                            ("crew", "workers", i, "skill"), expected="a model folder written by `site-abs train`",
                            fix="train the skill first, or use executor: surrogate (it needs calibration.json only)")
        if m.executor == "surrogate" and skill not in checked:
            try:
                load_calibration(skill)
            except ModelFileError as exc:
                raise loc.error(str(exc), ("crew", "workers", i, "skill"),
                                expected="a skill folder with calibration.json (the surrogate needs it)") from exc
            checked.add(skill)
        entries.append((w.id, w.count, w.kind, skill, tools[w.tool]))
        works.append(_works(w.kind, w.works, loc, ("crew", "workers", i, "works")))
    total = sum(e[1] for e in entries)
    if total > MAX_WORKERS:
        raise loc.error(f"{total} workers exceed the limit of {MAX_WORKERS}", ("crew", "workers"),
                        fix="split the site into several scenarios (site_abs/limits.py lists the limits)")
    if m.executor == "physics" and total > MAX_PHYSICS_WORKERS:
        raise loc.error(f"{total} workers, but one physics world simulates at most {MAX_PHYSICS_WORKERS}",
                        ("crew", "workers"), fix="use executor: surrogate for a crew this large")
    workers = expand_workers(entries, works)
    seen: dict[str, int] = {}
    for spec in workers:
        if spec.id in seen:
            raise loc.error(f"duplicate worker id '{spec.id}'", ("crew", "workers"),
                            fix="give every crew entry a distinct id (count: N names them id_0..id_N-1)")
        seen[spec.id] = spec.index
    return workers


def calendar_from_model(c: CalendarModel, loc: Locator) -> CalendarSpec:
    shifts = []
    for i, s in enumerate(c.shifts):
        p = ("calendar", "shifts", i)
        a, b = clock_seconds(s.start), clock_seconds(s.end)
        if b <= a:
            raise loc.error(f"shift ends ({s.end}) before it starts ({s.start})", (*p, "end"),
                            fix="shifts lie within one day; split a night shift at midnight into two shifts")
        breaks = []
        for j, br in enumerate(s.breaks):
            q = (*p, "breaks", j)
            ba, bb = clock_seconds(br.start), clock_seconds(br.end)
            if bb <= ba:
                raise loc.error(f"break ends ({br.end}) before it starts ({br.start})", (*q, "end"))
            if ba < a or bb > b:
                raise loc.error(f"break {br.start}-{br.end} is outside its shift {s.start}-{s.end}", q,
                                fix="move the break inside the shift")
            breaks.append((ba, bb, j))
        breaks.sort()
        for (_, e0, _), (s1, _, j1) in zip(breaks, breaks[1:], strict=False):
            if s1 < e0:
                raise loc.error("breaks overlap", (*p, "breaks", j1), fix="make breaks disjoint")
        shifts.append((a, b, i, tuple((x, y) for x, y, _ in breaks)))
    shifts.sort()
    for (_, e0, i0, _), (s1, _, i1, _) in zip(shifts, shifts[1:], strict=False):
        if s1 < e0:
            raise loc.error(f"shift {i1} overlaps shift {i0}", ("calendar", "shifts", i1, "start"),
                            fix="shifts must not overlap; start this one when the other ends")
    return CalendarSpec(tuple(ShiftSpec(a, b, br) for a, b, _, br in shifts), c.workdays_per_week, c.max_days)


def _positive(values: list[float], loc: Locator, path: FieldPath, what: str) -> None:
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise loc.error(f"{what} must be > 0, got {values}", path, expected="positive lengths [m]")


def drafts_from_model(m: ScenarioModel, loc: Locator) -> list[AreaDraft]:
    drafts: list[AreaDraft] = []
    ties = 0
    for k, a in enumerate(m.work_areas):
        p = ("work_areas", k)
        if isinstance(a, ExplicitAreaModel):
            drafts.append(explicit_area(a, k))
            ties += a.ties
            continue
        _positive(a.bar_spacing, loc, (*p, "bar_spacing"), "bar_spacing")
        _positive(a.area_size, loc, (*p, "area_size"), "area_size")
        if isinstance(a, SlabGenModel):  # also TableGenModel
            _positive(a.size, loc, (*p, "size"), "size")
            extent = list(a.size)
        else:
            h0, h1 = a.height_range
            if not 0.0 <= h0 < h1 <= 3.0:
                raise loc.error(f"height_range {a.height_range} is not a rising range inside [0, 3] m",
                                (*p, "height_range"), expected="[low, high] with 0 <= low < high <= 3")
            length = ((a.end[0] - a.start[0]) ** 2 + (a.end[1] - a.start[1]) ** 2) ** 0.5
            if length <= 0:
                raise loc.error("wall start and end are the same point", (*p, "end"), fix="give the face a length")
            extent = [length, h1 - h0]
        if len(drafts) + _cells(extent, a.area_size) > MAX_AREAS:
            raise loc.error(f"more than {MAX_AREAS} work areas", p, fix="use a larger area_size")
        points = grid_tie_points(extent, a.bar_spacing)  # before generating: the grid is allocated
        if ties + points > MAX_TIES:
            raise loc.error(f"bar_spacing {a.bar_spacing} over {extent} m gives {points:.3g} tie points; with the "
                            f"other areas more than the limit of {MAX_TIES} ties", (*p, "bar_spacing"),
                            fix="check the spacing (metres between bars, e.g. [0.2, 0.2])")
        new = generate_wall(a, k) if isinstance(a, WallGenModel) else generate_grid(a, k)
        drafts.extend(new)
        ties += sum(d.ties for d in new)
    if len(drafts) > MAX_AREAS:
        raise loc.error(f"{len(drafts)} work areas exceed the limit of {MAX_AREAS}", ("work_areas",),
                        fix="split the site into several scenarios, or use larger work areas")
    if ties > MAX_TIES:
        raise loc.error(f"{ties} ties exceed the limit of {MAX_TIES}", ("work_areas",),
                        fix="split the site into several scenarios")
    if not drafts:
        raise loc.error("the generators made no work areas (no tie point falls inside an area)", ("work_areas",),
                        fix="make area_size at least bar_spacing")
    return drafts


def _cells(size: list[float], cell: list[float]) -> int:
    return max(1, math.ceil(size[0] / cell[0] - 1e-9)) * max(1, math.ceil(size[1] / cell[1] - 1e-9))
