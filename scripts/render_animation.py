"""Animate the reference policy on the thesis maneuver for the README.

Run: ``python scripts/render_animation.py [--out docs/reference_policy.gif]`` (about 15 s on one
core). Track-v1 with restoring forces, the thesis's full controller (Case 8: GJM, position
feedback, attitude damping), 16 s at 10 frames per second, from the env's ``track`` camera; the
green marker is the reference. Needs an OpenGL backend (``MUJOCO_GL=egl`` headless).
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from baselines import ReferencePolicy  # noqa: E402
from usm_gym.envs import TrackEnv  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/reference_policy.gif", help="GIF file to write")
    parser.add_argument("--fps", type=int, default=10, help="frames per second (divides 50)")
    parser.add_argument("--width", type=int, default=400)
    parser.add_argument("--height", type=int, default=240)
    args = parser.parse_args()
    env = TrackEnv(render_mode="rgb_array", width=args.width, height=args.height)
    policy = ReferencePolicy(env)
    observation, _ = env.reset(seed=0)
    every = round(1.0 / (args.fps * env.dt))
    frames = [env.render()]
    for step in range(1, round(env.episode_seconds / env.dt) + 1):
        action, _ = policy.predict(observation)
        observation, _, terminated, truncated, info = env.step(action)
        if step % every == 0:
            frames.append(env.render())
        if terminated or truncated:
            break
    env.close()
    images = [Image.fromarray(np.asarray(frame)) for frame in frames]
    palette = images[len(images) // 2].quantize(colors=128)
    quantized = [image.quantize(palette=palette, dither=Image.Dither.NONE) for image in images]
    quantized[0].save(
        args.out, save_all=True, append_images=quantized[1:], duration=1000 // args.fps, loop=0
    )
    error = np.linalg.norm(info["position_error"]) * 100
    print(f"wrote {args.out}: {len(frames)} frames, final position error {error:.2f} cm")


if __name__ == "__main__":
    main()
