"""UR3 forward / inverse kinematics and quaternion helpers in JAX (one configuration; vmap outward).

Forward kinematics uses the standard (distal) DH convention and the UR3 DH table (sources S1,
S8, S9 in docs/SOURCES.md):

.. math::  A_i = R_z(\\theta_i)\\,T_z(d_i)\\,T_x(a_i)\\,R_x(\\alpha_i), \\qquad
           T_{tcp} = R_z(\\pi)\\, A_1 \\cdots A_6 \\, T_z(d_{tcp})

The leading :math:`R_z(\\pi)` maps UR's controller ``base`` frame (= DH frame 0) into ROS
``base_link`` = MJCF world (S10, S11). ``d_tcp`` = 0.085 m is the gripper's TCP site along tool0 z
(mjcf/ur3.xml). Quaternions are (w, x, y, z), Hamilton product.

Inverse kinematics is damped least squares (Wampler 1986; Buss 2004, eq. 11), warm-started and run
for a fixed number of iterations with ``lax.fori_loop``:

.. math::  \\Delta q = J^\\top (J J^\\top + \\lambda^2 I)^{-1} W e, \\qquad
           e = [\\,p^* - p;\\; w_r\\,\\mathrm{Log}(q^* \\otimes \\bar q)\\,]

followed by clamping to the joint limits. Targets that cannot be reached give the least-squares
pose; the result reports the residual and a ``clamped`` flag instead of NaN.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hdmpjax.typing import Array, Bool, Float

# UR3 (CB3) DH table (S1, S9 in docs/SOURCES.md).
D = (0.1519, 0.0, 0.0, 0.11235, 0.08535, 0.0819)
A = (0.0, -0.24365, -0.21325, 0.0, 0.0, 0.0)
ALPHA = (jnp.pi / 2, 0.0, 0.0, jnp.pi / 2, -jnp.pi / 2, 0.0)
TCP_OFFSET = 0.085
"""TCP distance along tool0 z (the ``tcp`` site in mjcf/ur3.xml)."""
TWO_PI = 2.0 * jnp.pi
Q_LOWER = jnp.array([-TWO_PI, -TWO_PI, -jnp.pi, -TWO_PI, -TWO_PI, -TWO_PI])
Q_UPPER = -Q_LOWER
"""Joint limits of mjcf/ur3.xml (S3, S7 in docs/SOURCES.md: ±360°, elbow ±180°)."""


# ---------------------------------------------------------------- quaternions (w, x, y, z)
def quat_mul(q1: Float[Array, "4"], q2: Float[Array, "4"]) -> Float[Array, "4"]:
    """Hamilton product q1 ⊗ q2."""
    w1, x1, y1, z1 = q1
    w2, x2, y2, z2 = q2
    return jnp.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def quat_conj(q: Float[Array, "4"]) -> Float[Array, "4"]:
    """Conjugate (= inverse of a unit quaternion)."""
    return q * jnp.array([1.0, -1.0, -1.0, -1.0])


def quat_normalize(q: Float[Array, "4"]) -> Float[Array, "4"]:
    """Unit quaternion with w >= 0 (canonical sign); the zero vector maps to identity."""
    n = jnp.linalg.norm(q)
    q = jnp.where(n > 1e-12, q / jnp.maximum(n, 1e-12), jnp.array([1.0, 0.0, 0.0, 0.0]))
    return jnp.where(q[0] < 0.0, -q, q)


def quat_from_axis_angle(axis: Float[Array, "3"], angle: Float[Array, ""]) -> Float[Array, "4"]:
    """q = (cos(θ/2), sin(θ/2)·axis) for a unit axis."""
    half = 0.5 * angle
    return jnp.concatenate([jnp.cos(half)[None], jnp.sin(half) * axis])


def quat_to_mat(q: Float[Array, "4"]) -> Float[Array, "3 3"]:
    """Rotation matrix of a unit quaternion."""
    w, x, y, z = q
    return jnp.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def mat_to_quat(R: Float[Array, "3 3"]) -> Float[Array, "4"]:
    """Quaternion of a rotation matrix (Shepperd 1978: branch on the largest of w², x², y², z²)."""
    t = jnp.trace(R)
    cands = jnp.stack(
        [
            jnp.array([1 + t, R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]),
            jnp.array(
                [R[2, 1] - R[1, 2], 1 + 2 * R[0, 0] - t, R[0, 1] + R[1, 0], R[0, 2] + R[2, 0]]
            ),
            jnp.array(
                [R[0, 2] - R[2, 0], R[0, 1] + R[1, 0], 1 + 2 * R[1, 1] - t, R[1, 2] + R[2, 1]]
            ),
            jnp.array(
                [R[1, 0] - R[0, 1], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1], 1 + 2 * R[2, 2] - t]
            ),
        ]
    )
    k = jnp.argmax(jnp.array([t, R[0, 0], R[1, 1], R[2, 2]]))
    return quat_normalize(cands[k])


def quat_log(q: Float[Array, "4"]) -> Float[Array, "3"]:
    """Rotation vector θ·axis of a unit quaternion (shortest way, θ in [0, π]); finite at θ = 0."""
    q = jnp.where(q[0] < 0.0, -q, q)
    v = q[1:]
    n2 = jnp.sum(v * v)
    n = jnp.sqrt(jnp.maximum(n2, 1e-30))
    scale = jnp.where(n2 > 1e-20, 2.0 * jnp.arctan2(n, q[0]) / n, 2.0 / jnp.maximum(q[0], 1e-12))
    return scale * v


def quat_error(q_target: Float[Array, "4"], q: Float[Array, "4"]) -> Float[Array, "3"]:
    """World-frame rotation vector that takes q to q_target: Log(q_target ⊗ q̄)."""
    return quat_log(quat_mul(q_target, quat_conj(q)))


def quat_slerp(
    q0: Float[Array, "4"], q1: Float[Array, "4"], s: Float[Array, ""]
) -> Float[Array, "4"]:
    """Spherical linear interpolation, q(s) = q0 ⊗ Exp(s·Log(q̄0 ⊗ q1)), shortest arc."""
    w = quat_log(quat_mul(quat_conj(q0), q1)) * s
    angle = jnp.linalg.norm(w)
    axis = w / jnp.maximum(angle, 1e-12)
    return quat_mul(q0, quat_from_axis_angle(axis, angle))


# ---------------------------------------------------------------- forward kinematics
def _frames(
    q: Float[Array, "6"],
) -> tuple[Float[Array, "7 3"], Float[Array, "7 3 3"], Float[Array, "4"]]:
    """World origins o_0..o_6, rotations R_0..R_6 of the DH frames and the quaternion of frame 6."""
    R = jnp.array(
        [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]
    )  # Rz(pi): base -> base_link
    quat = jnp.array([0.0, 0.0, 0.0, 1.0])
    p = jnp.zeros(3)
    origins, rots = [p], [R]
    ez, ex = jnp.array([0.0, 0.0, 1.0]), jnp.array([1.0, 0.0, 0.0])
    for i in range(6):
        c, s = jnp.cos(q[i]), jnp.sin(q[i])
        ca, sa = jnp.cos(ALPHA[i]), jnp.sin(ALPHA[i])
        p = p + R @ jnp.array([A[i] * c, A[i] * s, D[i]])
        R = R @ jnp.array([[c, -s * ca, s * sa], [s, c * ca, -c * sa], [0.0, sa, ca]])
        quat = quat_mul(
            quat, quat_mul(quat_from_axis_angle(ez, q[i]), quat_from_axis_angle(ex, ALPHA[i]))
        )
        origins.append(p)
        rots.append(R)
    return jnp.stack(origins), jnp.stack(rots), quat_normalize(quat)


def flange_fk(q: Float[Array, "6"]) -> tuple[Float[Array, "3"], Float[Array, "4"]]:
    """tool0 / flange pose (DH frame 6) in base_link: position (3,), quaternion (4,) wxyz."""
    o, _, quat = _frames(q)
    return o[6], quat


def fk(q: Float[Array, "6"]) -> tuple[Float[Array, "3"], Float[Array, "4"]]:
    """TCP pose in the world (= base_link): p = o_6 + d_tcp·z_6, orientation of tool0."""
    o, R, quat = _frames(q)
    return o[6] + TCP_OFFSET * R[6][:, 2], quat


def jacobian(q: Float[Array, "6"]) -> Float[Array, "6 6"]:
    """Geometric TCP Jacobian [J_v; J_ω]: column i = [z_{i-1} × (p - o_{i-1}); z_{i-1}] (revolute
    joints)."""
    o, R, _ = _frames(q)
    z = R[:6, :, 2]
    p = o[6] + TCP_OFFSET * R[6][:, 2]
    jv = jnp.cross(z, p[None, :] - o[:6])
    return jnp.concatenate([jv.T, z.T], axis=0)


# ---------------------------------------------------------------- inverse kinematics
class IKResult(NamedTuple):
    """Solution of :func:`ik` (all finite)."""

    q: Float[Array, "6"]
    pos_err: Float[Array, ""]
    """|p* - p(q)| [m] at the returned q."""
    rot_err: Float[Array, ""]
    """Rotation angle between target and reached orientation [rad]."""
    clamped: Bool[Array, ""]
    """True if the target was not reached (residual above tolerance) or a joint sits on its
    limit."""


def ik(
    pos: Float[Array, "3"],
    quat: Float[Array, "4"],
    q0: Float[Array, "6"],
    iterations: int = 8,
    damping: float = 1e-2,
    rot_weight: float = 0.2,
    max_step: float = 0.4,
    tol_pos: float = 1e-3,
    tol_rot: float = 1e-2,
) -> IKResult:
    """Damped-least-squares IK for the TCP, warm-started from ``q0`` (module docstring for the
    update).

    Args:
      pos: target TCP position (3,) [m], world frame.
      quat: target orientation (4,) wxyz (need not be normalised).
      q0: warm start (6,) [rad], e.g. the previous control step's solution.
      iterations: fixed number of DLS iterations (static).
      damping: λ in metres-equivalent units.
      rot_weight: w_r, metres per radian weighting of the orientation rows.
      max_step: cap on |Δq|_∞ per iteration [rad] (keeps steps near singularities small).
      tol_pos, tol_rot: residual tolerances for the ``clamped`` flag.
    Returns:
      IKResult(q (6,), pos_err, rot_err, clamped).
    """
    quat = quat_normalize(quat)
    w = jnp.array([1.0, 1.0, 1.0, rot_weight, rot_weight, rot_weight])
    pos, q0 = jnp.asarray(pos, q0.dtype), jnp.clip(q0, Q_LOWER, Q_UPPER)

    def body(_, q):
        p, qc = fk(q)
        e = w * jnp.concatenate([pos - p, quat_error(quat, qc)])
        J = w[:, None] * jacobian(q)
        dq = J.T @ jnp.linalg.solve(J @ J.T + damping**2 * jnp.eye(6), e)
        dq = dq * jnp.minimum(1.0, max_step / jnp.maximum(jnp.max(jnp.abs(dq)), 1e-12))
        return jnp.clip(q + dq, Q_LOWER, Q_UPPER)

    q = jax.lax.fori_loop(0, iterations, body, q0)
    p, qc = fk(q)
    pos_err = jnp.linalg.norm(pos - p)
    rot_err = jnp.linalg.norm(quat_error(quat, qc))
    at_limit = jnp.any((q <= Q_LOWER + 1e-9) | (q >= Q_UPPER - 1e-9))
    clamped = (pos_err > tol_pos) | (rot_err > tol_rot) | at_limit
    return IKResult(q=q, pos_err=pos_err, rot_err=rot_err, clamped=clamped)
