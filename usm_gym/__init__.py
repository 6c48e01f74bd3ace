"""usm-gym: an underwater swimming manipulator as a MuJoCo control and RL benchmark.

Layers: :mod:`usm_gym` (robot model, kinematics, simulation, environments) is imported by
``baselines`` (classical controllers) and ``agents`` (residual RL), never the other way round.
"""

import os

# Headless machines render through EGL unless told otherwise; this must precede `import mujoco`.
if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

from usm_gym.registration import register_environments  # noqa: E402
from usm_gym.robot import RobotModel, load_robot  # noqa: E402

register_environments()

__all__ = ["RobotModel", "load_robot"]
__version__ = "0.3.0"
