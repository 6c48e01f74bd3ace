"""Render the README picture of the USM: ``python scripts/render_picture.py [--out docs/usm.png]``.

Needs an OpenGL backend; headless machines use ``MUJOCO_GL=egl`` (the default set here).
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import matplotlib.image  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from usm_gym import mjcf  # noqa: E402
from usm_gym.physics import USMPhysics  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="docs/usm.png", help="PNG file to write")
    parser.add_argument("--camera", default="overview", help="camera name in scene.xml")
    args = parser.parse_args()
    physics = USMPhysics(mjcf.load_model())
    physics.set_configuration(np.deg2rad([20, 10, -25, -15, 30, 20, -20, -10]))
    options = mujoco.MjvOption()
    options.sitegroup[3] = True  # thruster directions and the end-effector marker
    with mujoco.Renderer(physics.model, height=360, width=960) as renderer:
        renderer.update_scene(physics.data, camera=args.camera, scene_option=options)
        matplotlib.image.imsave(args.out, renderer.render())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
