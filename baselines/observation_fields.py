"""The observation entries the controller kernels read, by name and as indices into the start
indices a controller passes its kernels (``fields``: -1 where an env has no such entry)."""

FIELDS = (
    "joint_pos", "base_pos", "base_quat", "base_lin_vel", "base_ang_vel", "ee_pos", "ee_quat",
    "ee_twist", "ref_pos", "ref_vel", "ref_quat", "ref_ang_vel", "phase", "joint_vel",
)
"""The observation entries the kernels read, passed as start indices (-1: not in this env)."""
(
    JOINT_POS, BASE_POS, BASE_QUAT, BASE_LIN_VEL, BASE_ANG_VEL, EE_POS, EE_QUAT, EE_TWIST,
    REF_POS, REF_VEL, REF_QUAT, REF_ANG_VEL, PHASE, JOINT_VEL,
) = range(len(FIELDS))
