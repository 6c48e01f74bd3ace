"""How well eq. 3.24 predicts where a still USM settles.

Run: ``python benchmarks/equilibrium_settling.py``.

Holds random joint configurations in the full model (hydrostatics and fluid on) for 100 s and
prints, per configuration, the predicted tilt change, the final tilt error (angle between
gravity's direction in the base frame, predicted and settled) and the full orientation error,
which includes the rotation about the vertical that hydrostatics leaves free.
"""

from __future__ import annotations

import numpy as np

from baselines.hydrostatics import equilibrium_orientation
from usm_gym.envs import TrackEnv
from usm_gym.frames import DOWN
from usm_gym.spatial import rotation_vector


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.rad2deg(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def main() -> None:
    env = TrackEnv()
    rng = np.random.default_rng(0)
    header = (
        "configuration",
        "predicted tilt change [deg]",
        "tilt error [deg]",
        "orientation error [deg]",
    )
    print("| " + " | ".join(header) + " |\n|" + " --- |" * len(header))
    for trial in range(5):
        q = rng.uniform(-0.5, 0.5, 8)
        env.reset(seed=trial, options={"joint_pos": q})
        start = env.physics.base_rotation()
        prediction = equilibrium_orientation(env.robot, q, start)
        for _ in range(5000):
            env.step(np.zeros(15))
        settled = env.physics.base_rotation()
        tilt = angle_between(settled.T @ DOWN, prediction.T @ DOWN)
        full = float(np.rad2deg(np.linalg.norm(rotation_vector(settled @ prediction.T))))
        change = angle_between(start.T @ DOWN, prediction.T @ DOWN)
        print(f"| {trial} | {change:.1f} | {tilt:.2f} | {full:.1f} |")


if __name__ == "__main__":
    main()
