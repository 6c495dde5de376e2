"""How the VecEnvs that step envs in parallel (threads, processes) share the envs out."""

from __future__ import annotations


def split_envs(num_envs: int, n_threads: int) -> list[range]:
    """Contiguous, near-equal index ranges, one per thread or process (the first goes to the calling one)."""
    n = max(1, min(n_threads, num_envs))
    bounds = [round(k * num_envs / n) for k in range(n + 1)]
    return [range(bounds[k], bounds[k + 1]) for k in range(n)]
