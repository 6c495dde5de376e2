"""``site-abs train SKILL_SPEC --preset NAME --steps N --seed S --out models/NAME [--resume] [--init-from MODEL]
[--checkpoint-every N] [--vec-env dummy|threaded|batched|process] [--vec-threads N]
[--update-threads N]``."""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train a skill from its spec (BC, GAIL or BC→GAIL on SB3 PPO)")
    p.add_argument("spec", type=Path, help="skill spec YAML, e.g. workers/skill_specs/rebar_tie.yaml")
    p.add_argument("--preset", default=None, help="training preset: fast (default from the spec) or paper")
    p.add_argument("--method", choices=["bc", "gail", "bc_gail"], default=None, help="override the preset's method")
    p.add_argument("--steps", type=int, default=1_000_000, help="environment samples to train for")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--out", type=Path, required=True, help="model folder to write, e.g. models/rebar_tie")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in --out")
    p.add_argument("--init-from", type=Path, default=None,
                   help="warm-start policy, normaliser and discriminator from this model folder (manifest verified)")
    p.add_argument("--checkpoint-every", type=int, default=None, metavar="N",
                   help="samples between checkpoints in --out/ckpt (default: the preset's); a killed run resumed "
                        "with --resume loses at most this many samples (checkpoints are taken at rollout ends)")
    p.add_argument("--vec-env", choices=["dummy", "threaded", "batched", "process"], default=None,
                   help="how the envs are stepped (default: the preset's): batched = all envs in one native call on "
                        "--vec-threads threads (tying skills); threaded = each env's step on a thread pool; dummy = "
                        "SB3 DummyVecEnv; process = forked processes, each stepping its share of the envs (envs whose "
                        "step is mostly Python: the walk). All give the same rollouts bit for bit")
    p.add_argument("--vec-threads", type=int, default=None, metavar="N",
                   help="threads that step the envs (batched, threaded; the calling one included) or processes (process) "
                        "(default: the preset's)")
    p.add_argument("--update-threads", type=int, default=None, metavar="N",
                   help="torch threads of the PPO and discriminator updates (default: the preset's; same results)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from workers.errors import ConfigError
    from workers.training import TrainRequest, get_preset, load_skill_spec, train

    spec = load_skill_spec(args.spec)
    if args.steps <= 0:
        raise ConfigError(f"--steps must be a positive number of samples, got {args.steps}")
    preset = get_preset(args.preset or spec.preset, args.method)
    if args.checkpoint_every is not None:
        if args.checkpoint_every <= 0:
            raise ConfigError(f"--checkpoint-every must be a positive number of samples, got {args.checkpoint_every}")
        preset = dataclasses.replace(preset, checkpoint_every=args.checkpoint_every)
    if args.vec_env is not None:
        preset = dataclasses.replace(preset, vec_env=args.vec_env)
    if args.vec_threads is not None:
        preset = dataclasses.replace(preset, vec_threads=args.vec_threads)  # the preset checks the value
    if args.update_threads is not None:
        preset = dataclasses.replace(preset, update_threads=args.update_threads)
    command = "site-abs " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv else ""
    from workers.skills import validate_tie_candidate

    validator = validate_tie_candidate if getattr(spec, "selection", None) is not None else None
    out = train(TrainRequest(spec, preset, args.steps, args.seed, args.out, args.resume,
                             not args.no_progress, command, args.init_from, validator))
    print(f"model written to {out}")
    return 0
