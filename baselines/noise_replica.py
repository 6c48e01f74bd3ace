"""Noise replicas: the same seeded episodes with the sensors' noise drawn again, so that a
difference between two policies can be told from the noise's luck (``benchmarks/noise_replicas.py``,
``benchmarks/selection_oracle.py``)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class NoiseReplica(gym.Wrapper):
    """The episodes of ``env`` with the sensor noise after each reset drawn from another seed:
    ``replica`` 0 leaves the episode as it is; replica k > 0 reseeds the env's generator with
    (seed, k) once the reset has drawn the episode (trajectory, current, start, the first
    observation), so every later observation's noise is a new draw of the same distribution.
    Track-v1 draws nothing else after its reset."""

    def __init__(self, env: gym.Env, replica: int) -> None:
        super().__init__(env)
        if replica < 0:
            raise ValueError(f"replica must be >= 0, got {replica}")
        self.replica = replica

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        result = self.env.reset(seed=seed, options=options)
        if self.replica:
            if seed is None:
                raise ValueError("a noise replica needs the episode's seed")
            self.env.unwrapped.np_random = np.random.default_rng([seed, self.replica])
        return result
