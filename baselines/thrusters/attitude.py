"""Attitude damping toward the predicted hydrostatic equilibrium (the thesis's Case 8)."""

from __future__ import annotations

from typing import NamedTuple

import numba

from baselines.compiled_attitude import attitude_wrench
from baselines.observation_fields import BASE_ANG_VEL, BASE_QUAT, PHASE
from baselines.thrusters.allocation import allocate_thrust
from baselines.thrusters.registry import register_thruster_part
from usm_gym.compiled_linalg import rotation_from_quaternion
from usm_gym.validation import as_bool, as_finite_number


class AttitudeDamping(NamedTuple):
    """Quaternion PD of the base orientation toward its predicted hydrostatic equilibrium
    (eq. 3.24, 3.33), K_p = ``kp`` [N m], K_d = ``kd`` [N m s], restoring moment compensated;
    from the step the reference ends (phase 1, the thesis's Case 8) with ``after_reference``,
    else always."""

    kp: float = 100.0
    kd: float = 20.0
    after_reference: bool = True

    def checked(self, control_dt: float) -> AttitudeDamping:
        """The gains as finite numbers >= 0 (``ValueError`` naming the one that is not)."""
        return AttitudeDamping(
            as_finite_number(self.kp, "kp", minimum=0.0),
            as_finite_number(self.kd, "kd", minimum=0.0),
            as_bool(self.after_reference, "after_reference"),
        )


@numba.njit(cache=True, error_model="numpy")
def attitude_thrust(
    part, inputs, fields, plant, allocation, switches, base_state, thrusts
):  # pragma: no cover - compiled; baselines.attitude is the reference it is tested against
    """Per row: once on (``switches[row, 0]``, set when the phase reaches 1 or at once without
    ``after_reference``), the wrench of :func:`baselines.compiled_attitude.attitude_wrench`
    allocated through B(q)."""
    for row in range(thrusts.shape[0]):
        observation = inputs.observations[row]
        on = switches[row, 0] or observation[fields[PHASE]] >= 1.0
        if not (on or not part.after_reference):
            continue
        switches[row, 0] = True
        R_I0 = rotation_from_quaternion(observation[fields[BASE_QUAT] : fields[BASE_QUAT] + 4])
        omega = observation[fields[BASE_ANG_VEL] : fields[BASE_ANG_VEL] + 3].copy()
        wrench = attitude_wrench(R_I0, omega, inputs.com[row], inputs.cob[row], part.kp,
                                 part.kd, plant.weight, plant.buoyancy)
        allocate_thrust(inputs.thrust_matrix[row], wrench, allocation, thrusts[row])


register_thruster_part(AttitudeDamping, attitude_thrust)
