"""Classical USM controllers usable as policies (thesis chapter 3), built on ``usm_gym``.

:class:`ReferencePolicy` is the thesis's full GJM controller, :class:`TraditionalPolicy` the
stationkeeping baseline of Case 0, and :func:`evaluate` measures either (or any SB3-style policy)
on a usm-gym environment.
"""

from baselines.controller import Controller
from baselines.estimators import EndEffectorFix
from baselines.evaluation import Rollout, evaluate, rollout, tracking_metrics
from baselines.joints import (
    BaseRateTask,
    EndEffectorTask,
    JointCentering,
    JointLimitKeeping,
    JointPart,
    JointSolver,
)
from baselines.policies import ReferencePolicy, TraditionalPolicy
from baselines.thrusters import AttitudeDamping, MassCenterKeeping, NoThrusters, Stationkeeping

__all__ = [
    "AttitudeDamping",
    "BaseRateTask",
    "Controller",
    "EndEffectorFix",
    "EndEffectorTask",
    "JointCentering",
    "JointLimitKeeping",
    "JointPart",
    "JointSolver",
    "MassCenterKeeping",
    "NoThrusters",
    "ReferencePolicy",
    "Stationkeeping",
    "Rollout",
    "TraditionalPolicy",
    "evaluate",
    "rollout",
    "tracking_metrics",
]
