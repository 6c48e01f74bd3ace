"""Shared fixtures. Rendering tests need a headless OpenGL backend: EGL unless told otherwise."""

import importlib.util
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from usm_gym import mjcf  # noqa: E402
from usm_gym.physics import USMPhysics  # noqa: E402
from usm_gym.robot import load_robot  # noqa: E402

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
RL_EXTRA = all(importlib.util.find_spec(name) is not None
               for name in ("stable_baselines3", "sb3_contrib", "torch"))
"""Whether the ``rl`` extra is installed: without it the modules that import it are not
collected and the tests marked ``rl`` skip (``pip install -e ".[test]"`` runs them all)."""
collect_ignore = [] if RL_EXTRA else ["test_hardening.py", "test_scenarios.py",
                                      "interrupting.py"]


def pytest_collection_modifyitems(config, items):
    if RL_EXTRA:
        return
    skip = pytest.mark.skip(reason="needs the rl extra: pip install -e '.[rl]'")
    for item in items:
        if "rl" in item.keywords:
            item.add_marker(skip)


def load_benchmark(name: str):
    """A benchmarks/ script as a module (to test its functions and its ``main``), importable
    by ``name`` (so that its functions pickle, for its worker processes)."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def robot():
    return load_robot()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def vacuum():
    """The robot alone in space: no gravity, no fluid, no buoyancy."""
    model = mjcf.load_model(hydrodynamics=False)
    model.opt.gravity[:] = 0.0
    return USMPhysics(model)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    quat = rng.normal(size=4)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, quat / np.linalg.norm(quat))
    return rotation.reshape(3, 3)


def random_configuration(robot, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(robot.joint_lower, robot.joint_upper)
