"""The fast design model (MuJoCo's C kinematics on a private copy) and the small linear algebra
of the hot path, held equal to the numpy reference implementations."""

import numpy as np
import pytest
from conftest import random_configuration, random_rotation

from baselines import ReferencePolicy, TraditionalPolicy
from usm_gym import kinematics, linalg
from usm_gym.design_kinematics import DesignKinematics, ReferenceKinematics
from usm_gym.envs import TrackEnv
from usm_gym.robot import load_robot


@pytest.mark.parametrize("restoring, added_mass", [(True, None), (False, None), (True, 1.0)])
def test_design_kinematics_equal_the_numpy_reference(restoring, added_mass, rng):
    robot = load_robot(restoring)
    fast = DesignKinematics(robot, added_mass)
    reference = ReferenceKinematics(robot, added_mass)
    for _ in range(40):
        q, R_I0 = random_configuration(robot, rng), random_rotation(rng)
        fast.set_configuration(q)
        reference.set_configuration(q)
        weight = robot.total_mass * robot.gravity  # the scale of the restoring forces [N]
        for name, scale in (
            ("generalized_jacobian", 1.0),
            ("restoring_forces", weight),
            ("equilibrium_aware_jacobian", 1.0),
        ):
            np.testing.assert_allclose(
                getattr(fast, name)(R_I0), getattr(reference, name)(R_I0), atol=1e-10 * scale
            )
        np.testing.assert_allclose(
            fast.base_angular_jacobian(R_I0), reference.base_angular_jacobian(R_I0), atol=1e-10
        )
        for name in ("base_jacobian", "thrust_configuration_matrix", "end_effector_position"):
            np.testing.assert_allclose(
                getattr(fast, name)(), getattr(reference, name)(), atol=1e-10
            )
        np.testing.assert_allclose(  # MuJoCo's M (+ M_A) against the numpy sums
            fast.momentum_matrix(), reference.momentum_matrix(), atol=1e-10
        )
        for actual, expected in zip(
            (*fast.mass_and_buoyancy_centers(), *fast.center_jacobians()),
            (*reference.mass_and_buoyancy_centers(), *reference.center_jacobians()),
            strict=True,
        ):
            np.testing.assert_allclose(actual, expected, atol=1e-12)


def test_design_kinematics_recompute_after_a_new_configuration(robot, rng):
    fast = DesignKinematics(robot)
    q1, q2 = random_configuration(robot, rng), random_configuration(robot, rng)
    fast.set_configuration(q1)
    first = fast.generalized_jacobian(np.eye(3)).copy(), fast.thrust_configuration_matrix().copy()
    fast.set_configuration(q2)
    np.testing.assert_allclose(
        fast.generalized_jacobian(np.eye(3)), kinematics.generalized_jacobian(robot, q2, np.eye(3))
    )
    assert not np.allclose(fast.thrust_configuration_matrix(), first[1])
    with pytest.raises(ValueError, match="finite"):
        fast.set_configuration(np.full(8, np.nan))


@pytest.mark.parametrize(
    "policy_class, kwargs",
    [(ReferencePolicy, {}), (ReferencePolicy, {"gjm": "hydrodynamic"}), (TraditionalPolicy, {})],
)
def test_policies_act_the_same_with_either_kinematics(policy_class, kwargs):
    """Twenty steps of a random-trajectory episode with hydrostatics: the actions from the MuJoCo
    design model and from the numpy reference agree to rounding."""
    env = TrackEnv(trajectory="random", sensor_noise="realistic")
    fast = policy_class(env, **kwargs)
    reference = policy_class(env, kinematics="numpy", compiled="auto", **kwargs)
    observation, _ = env.reset(seed=2)
    observation[env.observation_structure["phase"]] = 1.0  # attitude damping on as well
    for _ in range(20):
        action, _ = fast.predict(observation)
        expected, _ = reference.predict(observation)
        np.testing.assert_allclose(action, expected, atol=1e-6)  # float32 actions
        observation, *_ = env.step(action)
    with pytest.raises(ValueError, match="unknown kinematics 'c'; valid: \\['mujoco', 'numpy'\\]"):
        policy_class(env, kinematics="c")


def test_small_linear_algebra_matches_numpy(rng):
    for _ in range(50):
        A = rng.normal(size=(6, 6))
        A = A @ A.T
        smallest = np.linalg.eigvalsh(A)[0]
        assert linalg.is_positive_definite(A - 0.5 * smallest * np.eye(6))
        assert not linalg.is_positive_definite(A - 1.5 * smallest * np.eye(6))
    for _ in range(200):
        J = rng.normal(size=(3, 8)) * 10.0 ** rng.uniform(-3, 1, (3, 1))
        expected = np.linalg.svd(J, compute_uv=False)
        assert linalg.smallest_singular_value(J) == pytest.approx(
            expected[-1], abs=1e-12 * expected[0]
        )
        J6 = rng.normal(size=(6, 8))
        assert linalg.smallest_singular_value(J6) == pytest.approx(
            np.linalg.svd(J6, compute_uv=False)[-1], rel=1e-12
        )
        A = J.T @ J + 0.1 * np.eye(8)
        rhs = rng.normal(size=8)
        np.testing.assert_allclose(linalg.solve_spd(A, rhs), np.linalg.solve(A, rhs), rtol=1e-10)
    tall = rng.normal(size=(9, 8))  # a stacked task: its own eight singular values
    assert linalg.smallest_singular_value(tall) == pytest.approx(
        np.linalg.svd(tall, compute_uv=False)[-1], rel=1e-12
    )
    with pytest.raises(np.linalg.LinAlgError, match="positive definite"):
        linalg.solve_spd(np.diag([1.0, -1.0]), np.ones(2))
