"""Training: state-transition discriminator, GAIL on stable-baselines3 PPO, behaviour cloning, presets."""

from workers.training.adapter import TrainingAdapter
from workers.training.batched_vec import BatchedVecEnv, mj_step_address
from workers.training.bc import BCConfig, behaviour_clone
from workers.training.checkpoint import (
    load_tensors,
    save_tensors,
    sha256_file,
    verify_manifest,
    write_json,
    write_manifest,
)
from workers.training.demo_data import BCData, demo_transitions
from workers.training.demos import _load_clips
from workers.training.discriminator import DiscriminatorTrainer
from workers.training.gail import DiscriminatorUpdateCallback, GAILRewardWrapper, Pairing
from workers.training.presets import Preset, get_preset
from workers.training.session import TrainRequest
from workers.training.spec import load_skill_spec
from workers.training.threaded_vec import VEC_ENVS, ThreadedVecEnv, make_vec_env
from workers.training.trainer import ThreadPhaseCallback, train
from workers.training.vec_chunks import split_envs

__all__ = ["BCConfig", "BCData", "BatchedVecEnv", "DiscriminatorTrainer", "DiscriminatorUpdateCallback", "GAILRewardWrapper", "Pairing", "Preset", "ThreadedVecEnv", "ThreadPhaseCallback", "TrainRequest", "TrainingAdapter", "VEC_ENVS", "_load_clips", "behaviour_clone", "demo_transitions", "get_preset", "load_skill_spec", "load_tensors", "make_vec_env", "mj_step_address", "save_tensors", "sha256_file", "split_envs", "train", "verify_manifest", "write_json", "write_manifest"]
