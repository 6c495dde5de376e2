"""Evaluate a model folder and write ``metrics.json``, ``card.md`` and ``learning_curve.png``."""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from workers import safe_read
from workers.atomic import write_text
from workers.errors import ConfigError, ModelFileError
from workers.manifest import read_manifest
from workers.output_dir import check_replaceable, replace_dir
from workers.skills.curve import learning_curve_png
from workers.skills.evaluate import EpisodeResult, Policy, compare_methods, evaluate, summarise, zero_policy
from workers.skills.heights import (
    RANDOM_HEIGHT_SEED,
    SUCCESS_BAR,
    evaluation_heights,
    validated_range,
    validated_ranges,
)
from workers.skills.loader import Skill
from workers.skills.tie_card import fmt as _fmt
from workers.skills.tie_card import tie_bands, tie_lines
from workers.training import sha256_file, write_json


def _training_block(skill: Skill) -> dict[str, Any]:
    t = skill.training
    return {"samples": t["samples"], "wall_clock_s": t["wall_clock_s"], "samples_per_s": t["samples_per_s"],
            "preset": t["preset"]["name"], "method": t["method"], "seed": t["seed"], "command": t["command"]}


def _policy_for(model: Path, method: str, main: Skill) -> tuple[Policy, dict[str, Any]]:
    if method == "reference":
        return zero_policy, {"method": "reference", "samples": 0, "note": "kinematic reference, residual 0"}
    folder = model / "methods" / method
    if folder.is_dir():
        s = Skill.load(folder)
        return s.act, _training_block(s)
    if method == main.training["method"]:
        return main.act, _training_block(main)
    raise ConfigError(f"--methods {method}: no comparison model at {folder}; train it with "
                      f"`site-abs train ... --method {method} --out {folder}` or use 'reference'")


def check_request(model: Path, main: Skill, heights: Sequence[float], episodes: int, methods: Sequence[str],
                  seed: int) -> None:
    """Raise ConfigError for an evaluation that cannot give a result: before anything runs or is written."""
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}; fix: e.g. --episodes 100")
    if seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {seed}; fix: e.g. --seed 10000")
    lo, hi = main.env_config.height_range
    if not heights:
        raise ConfigError(f"--heights: no height given; fix: heights in the skill's range [{lo}, {hi}] m")
    bad = [h for h in heights if not (math.isfinite(h) and lo <= h <= hi)]
    if bad:
        raise ConfigError(f"--heights {' '.join(map(str, bad))}: outside the range the skill {main.name} was trained "
                          f"for ({model / 'training.json'}: env.height_range [{lo}, {hi}] m); fix: heights in "
                          "that range")
    for name in methods:
        if name != "reference" and not (model / "methods" / name).is_dir() and name != main.training.get("method"):
            raise ConfigError(f"--methods {name}: no comparison model at {model / 'methods' / name}; train it with "
                              f"`site-abs train ... --method {name} --out {model / 'methods' / name}` or use "
                              "'reference'")




def check_card_overwrite(model: Path, out: Path | None, update_card: bool) -> None:
    """Raise before an evaluation that would overwrite ``model``'s card.md / metrics.json without
    ``update_card``, or replace an ``out`` folder holding anything but earlier site-abs output."""
    if out is not None:
        check_replaceable(out)
        return
    shipped = [n for n in ("card.md", "metrics.json") if os.path.lexists(Path(model) / n)]
    if shipped and not update_card:
        raise ConfigError(f"{model}: already holds {' and '.join(shipped)} (the model's shipped evaluation), which "
                          "this would overwrite; fix: pass --out DIR to write the new evaluation elsewhere, or "
                          "--update-card to replace them")


def evaluate_and_write(model: Path, heights: Sequence[float] | None, episodes: int, methods: Sequence[str],
                       seed: int, out: Path | None = None, update_card: bool = False) -> dict[str, Any]:
    """Evaluate ``model`` and write ``metrics.json``, ``card.md`` (and ``learning_curve.png``) into ``out``
    (a folder replaced only if it holds nothing but earlier site-abs output), or, without ``out``, into the
    model folder: there an existing card or metrics (the shipped evaluation) is replaced only with
    ``update_card``. Everything is checked before the first episode runs."""
    from tqdm import tqdm

    model = Path(model)
    main = Skill.load(model)
    lo, hi = main.env_config.height_range
    grid, extra = evaluation_heights(lo, hi)
    if heights is None:  # the whole declared range: a fine grid plus random heights (workers.skills.heights)
        heights = [*grid, *extra]
    else:
        grid, extra = list(heights), []
    check_request(model, main, heights, episodes, methods, seed)
    check_card_overwrite(model, out, update_card)
    env = main.make_env()
    names = ["shipped", *methods]
    # Every comparison model is loaded (its manifest verified) before the first episode: a broken one stops
    # the evaluation now, not after the others have run.
    loaded = {name: (main.act, _training_block(main)) if name == "shipped" else _policy_for(model, name, main)
              for name in names}
    bar = tqdm(total=len(names) * len(heights) * episodes, unit="ep", file=sys.stderr, dynamic_ncols=True)
    results: dict[str, Sequence[EpisodeResult]] = {}
    blocks: dict[str, dict[str, Any]] = {}
    for name in names:
        policy, block = loaded[name]
        bar.set_description(name)
        results[name] = evaluate(env, policy, heights, episodes, seed, progress=bar.update)
        blocks[name] = block
    bar.close()
    on_grid = {round(h, 4) for h in grid}
    shipped = results["shipped"]
    table = summarise([r for r in shipped if round(r.height, 4) in on_grid], env)
    vr = validated_range(table)
    metrics: dict[str, Any] = {
        "episodes_per_height": episodes,
        "heights": table,
        "random_heights": summarise([r for r in shipped if round(r.height, 4) not in on_grid], env, 3)
        if extra else {},
        "random_heights_seed": RANDOM_HEIGHT_SEED if extra else None,
        "validated_range": None if vr is None else {"lo_m": vr.lo, "hi_m": vr.hi, "success_bar": vr.bar,
                                                    "max_gap_m": vr.step, "failed_heights_m": list(vr.failed)},
        # every passing run: scenarios may use the skill inside any of them (site_abs.scenario.convert)
        "validated_ranges": [{"lo_m": r.lo, "hi_m": r.hi, "max_gap_m": r.step} for r in validated_ranges(table)],
        "training": blocks["shipped"],
        "methods": {n: {"heights": summarise([r for r in results[n] if round(r.height, 4) in on_grid], env),
                        "random_heights": summarise([r for r in results[n] if round(r.height, 4) not in on_grid], env,
                                                    3) if extra else {}, "training": blocks[n]} for n in methods},
        "comparison": compare_methods(results) if len(results) > 1 else [],
        "tie_bands": tie_bands([r for r in shipped if round(r.height, 4) in on_grid]),
        "layout": "top level = shipped model; methods.<name> = comparison models (MODEL/methods/<name>) "
                  "evaluated on the same episode seeds; comparison = pairwise Mann-Whitney U",
    }
    if out is None:
        _write(model, model, main, metrics)
    else:
        with replace_dir(out, "site-abs eval") as tmp:
            _write(model, tmp, main, metrics)
    return metrics


def _write(model: Path, dest: Path, main: Skill, metrics: dict[str, Any]) -> None:
    write_json(dest / "metrics.json", metrics)
    _learning_curve(dest, main.training.get("history", []))
    write_text(dest / "card.md", render_card(model, main, metrics, dest))


def _learning_curve(model: Path, history: list[dict[str, Any]]) -> None:
    rows = [h for h in history if "success_rate" in h]
    if not rows:
        return
    rates = {"success rate (training episodes)": [r["success_rate"] for r in rows],
             "fall rate": [r["fall_rate"] for r in rows]}
    if "disc_mean_d_policy" in rows[0]:  # a row without D (or D stored as null) is a gap
        rates["mean D(policy)"] = [r.get("disc_mean_d_policy") for r in rows]
    learning_curve_png(model / "learning_curve.png", [r["samples"] for r in rows], rates)


def _validated_lines(m: dict[str, Any]) -> list[str]:
    """The random-height check and the validated range (where scenarios may use the skill)."""
    out: list[str] = []
    rnd = m.get("random_heights") or {}
    if rnd:
        rates = [r["success_rate"] for r in rnd.values()]
        out += ["", f"Random heights (seed {m.get('random_heights_seed')}, {len(rnd)} heights drawn from the declared "
                f"range, same episodes): success {min(rates):.2f}–{max(rates):.2f} (mean {sum(rates) / len(rates):.2f}); "
                "per height in metrics.json `random_heights`."]
    vr = m.get("validated_range")
    if vr is None:
        out += ["", f"**Validated range: none** — no evaluated height reached {SUCCESS_BAR:.0%} success; scenarios "
                "are refused for this skill."]
    else:
        failed = ", ".join(f"{h:.2f}" for h in vr["failed_heights_m"]) or "none"
        runs = m.get("validated_ranges") or [vr]
        spans = ", ".join(f"{r['lo_m']:.2f}–{r['hi_m']:.2f}" for r in runs)
        out += ["", f"**Validated range: {vr['lo_m']:.2f}–{vr['hi_m']:.2f} m** (the longest run of grid heights each ≥ "
                f"{vr['success_bar']:.0%} success; heights below the bar: {failed}). Passing runs: {spans} m; "
                "`site-abs validate` and `run` refuse areas outside all of them for this skill."]
    return out


def _machine(preset: dict[str, Any]) -> str:
    """How the run stepped its envs and used torch, from the preset in training.json (older runs: DummyVecEnv)."""
    vec = preset.get("vec_env", "dummy")
    envs = {"dummy": "DummyVecEnv", "threaded": "ThreadedVecEnv", "batched": "BatchedVecEnv"}.get(vec, vec)
    if vec != "dummy":
        envs += f" on {preset.get('vec_threads', 1)} threads"
    return (f"{envs}; torch threads {preset.get('torch_threads', 1)} in rollouts, "
            f"{preset.get('update_threads', 1)} in updates")


def _mean_of(rows: list[dict[str, Any]], key: str) -> float | None:
    """Mean of ``key`` over the rows that have a number for it (older metrics lack the newer keys)."""
    vals = [r[key] for r in rows if isinstance(r.get(key), int | float)]
    return sum(vals) / len(vals) if vals else None


def _selection_lines(t: dict[str, Any]) -> list[str]:
    """Checkpoint selection (training.json's ``selection``), if the run had one."""
    sel = t.get("selection")
    if not sel:
        return []
    c = sel["config"]
    chosen = next(x for x in sel["candidates"] if x["step"] == sel["chosen_step"])
    last = max(sel["candidates"], key=lambda x: x["step"])
    return [f"- Checkpoint selection (`workers/training/selection.py`): {len(sel['candidates'])} candidates, one every "
            f"{c['every']:,} samples from {c['start']:.0%} of the run, each on {c['bins']} validation heights x "
            f"{c['episodes']} episodes (seed {c['seed']}, not the evaluation's); shipped: the candidate at "
            f"{chosen['step']:,} samples (lowest validation success {chosen['min_success']:.2f} at "
            f"{chosen['worst_height_m']:.2f} m, mean {chosen['mean_success']:.3f}); the last policy "
            f"({last['step']:,}) scored {last['min_success']:.2f} / {last['mean_success']:.3f}; selection took "
            f"{sel['wall_s']:.0f} s"]


def render_card(model: Path, skill: Skill, m: dict[str, Any], dest: Path | None = None) -> str:
    """The card of ``model``, written into ``dest`` (default: the model folder) beside its metrics.json."""
    dest = model if dest is None else dest
    t = skill.training
    lines = [f"# Skill card: {t['skill']} ({model})", "",
             "## What it does",
             "A humanoid worker (28 hinge DoF, PD position control at 30 Hz over 120 Hz physics) steps in to a "
             "work area, lowers to its height, keeps both hands in the area until the tie is done and stands up "
             f"again. Action mode: **{skill.env_config.action_mode}** "
             f"(residual scale {skill.env_config.residual_scale} rad on a kinematic reference blended from "
             "demonstrations by height). No root assistance of any kind.", "",
             "## How it was trained",
             f"- Command: `{t['command']}`",
             f"- Method: {t['method']}, preset `{t['preset']['name']}`, seed {t['seed']}",
             f"- Samples: {t['samples']:,}; wall-clock {t['wall_clock_s']:.0f} s; samples/s {t['samples_per_s']}",
             f"- Machine: 2 CPU cores; {_machine(t.get('preset', {}))}",
             *_selection_lines(t), "",
             f"## Results ({m['episodes_per_height']} episodes per height, default start, deterministic policy)", "",
             "| height [m] | success | falls | median completion [s] | demo completion [s] | median min hand dist [m] |",
             "|---|---|---|---|---|---|"]
    for h, r in m["heights"].items():
        lines.append(f"| {h} | {r['success_rate']:.2f} | {r['fall_rate']:.2f} | {_fmt(r['median_duration_s'])} | "
                     f"{_fmt(r['demo_duration_s'])} | {_fmt(r['min_hand_dist_m'], 3)} |")
    lines += _validated_lines(m)
    lines += tie_lines(m, skill)
    if m["methods"]:
        lines += ["", "## Method comparison (same episodes)", "",
                  "Per-height medians averaged over the grid: completion = time to finish the area from the start; "
                  "tie hand dist = the farther hand's distance to the tie point while tying; effort = RMS joint "
                  "torque; jerk = RMS joint jerk; lower = start to both hands in the area; rise = finish to the root "
                  "back at 95 % of standing height.", "",
                  "| method | samples | mean success | min success | mean falls | completion [s] | tie hand dist [m] "
                  "| effort [N·m] | jerk [rad/s³] | lower [s] | rise [s] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, block in [("shipped", {"heights": m["heights"], "training": m["training"]}), *m["methods"].items()]:
            hs = list(block["heights"].values())
            succ = sum(r["success_rate"] for r in hs) / len(hs)
            fall = sum(r["fall_rate"] for r in hs) / len(hs)
            cols = [_mean_of(hs, k) for k in ("median_duration_s", "tie_hand_dist_m", "effort_nm", "jerk", "lower_s",
                                              "rise_s")]
            lines.append(f"| {name} ({block['training'].get('method')}) | {block['training'].get('samples')} | "
                         f"{succ:.2f} | {min(r['success_rate'] for r in hs):.2f} | {fall:.2f} | {_fmt(cols[0])} | "
                         f"{_fmt(cols[1], 3)} | {_fmt(cols[2], 1)} | {_fmt(cols[3], 0)} | {_fmt(cols[4])} | "
                         f"{_fmt(cols[5])} |")
        lines += ["", "Mann-Whitney U (two-sided; unfinished episodes ranked as slowest):", "",
                  "| a | b | metric | U | p | median a | median b |", "|---|---|---|---|---|---|---|"]
        for r in m["comparison"]:
            lines.append(f"| {r['a']} | {r['b']} | {r['metric']} | {r['U']:.0f} | {r['p']:.3g} | "
                         f"{r['median_a']:.3f} | {r['median_b']:.3f} |")
    if os.path.lexists(model / "NOTES.md"):  # hand-written findings kept beside the generated card
        lines += ["", safe_read.read_text(model / "NOTES.md", limit=1 << 20, root=model, error=ModelFileError).strip()]
    if (dest / "learning_curve.png").exists():
        lines += ["", "## Learning curve", "", "![learning curve](learning_curve.png)"]
    lines += ["", "## Files and checksums", ""]
    manifest = read_manifest(model)
    lines += [f"- `{f}` sha256 `{d}`" for f, d in manifest.items()]
    lines += [f"- `metrics.json` sha256 `{sha256_file(dest / 'metrics.json')}`", ""]
    return "\n".join(lines)
