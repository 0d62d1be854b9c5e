"""UR3 robot model helpers: DH kinematics, quaternions, inverse kinematics."""

from hdmpjax.robot.kinematics import (
    IKResult,
    fk,
    flange_fk,
    ik,
    jacobian,
    mat_to_quat,
    quat_conj,
    quat_error,
    quat_mul,
    quat_normalize,
    quat_slerp,
    quat_to_mat,
)

__all__ = [
    "IKResult",
    "fk",
    "flange_fk",
    "ik",
    "jacobian",
    "mat_to_quat",
    "quat_conj",
    "quat_error",
    "quat_mul",
    "quat_normalize",
    "quat_slerp",
    "quat_to_mat",
]
