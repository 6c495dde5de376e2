"""Write a trained skill's model folder: weights, normaliser, discriminator, spec, config, manifest."""

from __future__ import annotations

import dataclasses
import platform
from typing import TYPE_CHECKING

import torch
import yaml

from workers.atomic import write_text
from workers.training.checkpoint import save_weights, write_json, write_manifest

if TYPE_CHECKING:
    from workers.training.session import TrainRequest, TrainSession


def save_model_folder(req: TrainRequest, sess: TrainSession) -> None:
    out = req.out
    files = ["skill.yaml", "training.json", *save_weights(out, sess)]
    files += sess.adapter.save_artifacts(out)
    write_text(out / "skill.yaml", yaml.safe_dump(req.spec.raw, sort_keys=False))
    samples = int(sess.model.num_timesteps) if req.preset.method != "bc" else 0
    write_json(out / "training.json", {
        "skill": req.spec.name,
        "method": req.preset.method,
        "preset": dataclasses.asdict(req.preset),
        "task": req.spec.raw.get("task"),
        "env": sess.adapter.env_config(),
        "seed": req.seed,
        "command": req.command,
        "samples": samples,
        "wall_clock_s": round(sess.elapsed_s, 1),
        "samples_per_s": round(samples / sess.elapsed_s, 1) if sess.elapsed_s > 0 else None,
        "history": sess.history,
        "versions": {"python": platform.python_version(), "torch": torch.__version__},
        "root_assistance": None,
        "init_from": sess.init_from,
        "selection": sess.selection,
    })
    write_manifest(out, files)
