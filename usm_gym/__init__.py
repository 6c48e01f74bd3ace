"""usm-gym: an underwater swimming manipulator as a MuJoCo control and RL benchmark.

Layers: :mod:`usm_gym` (robot model, kinematics, simulation, environments) is imported by
``baselines`` (classical controllers) and ``agents`` (residual RL), never the other way round.
"""

from usm_gym.registration import register_environments
from usm_gym.robot import RobotModel, load_robot

register_environments()

__all__ = ["RobotModel", "load_robot"]
__version__ = "0.1.0"
