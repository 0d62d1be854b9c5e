"""UR3 MJCF vs DH kinematics (DH table: docs/SOURCES.md; FK anchors computed from it), IK,
and MJX vs C MuJoCo on mjcf/pickplace.xml."""

from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from hdmpjax.robot import kinematics as K

XML = Path(__file__).resolve().parents[1] / "mjcf" / "pickplace.xml"

# FK anchors computed from the DH table: flange (tool0) position in ROS base_link, five
# configurations.
ANCHORS = [
    ((0, 0, 0, 0, 0, 0), (0.45690, 0.19425, 0.06655)),
    ((0, -np.pi / 2, 0, -np.pi / 2, 0, 0), (0.0, 0.19425, 0.69415)),
    ((-np.pi / 2, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0), (0.11235, -0.29860, 0.31365)),
    ((0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0), (0.29860, 0.11235, 0.31365)),
    ((0.3, -1.2, 1.5, -1.9, -1.57, 0.5), (0.32954, 0.21961, 0.23660)),
]


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(XML))


def _site_pose(m, d, q, name):
    d.qpos[:6] = q
    mujoco.mj_kinematics(m, d)
    return d.site(name).xpos.copy(), d.site(name).xmat.reshape(3, 3).copy()


@pytest.mark.parametrize(("q", "p_base_link"), ANCHORS)
def test_flange_matches_ur3_anchors(model, q, p_base_link):
    """DH FK and the MJCF flange site both reproduce the §4 base_link anchors (5 decimals given)."""
    p_dh, _ = K.flange_fk(jnp.asarray(q, jnp.float32))
    p_site, _ = _site_pose(model, mujoco.MjData(model), q, "flange")
    np.testing.assert_allclose(p_site, p_base_link, atol=6e-6)
    np.testing.assert_allclose(np.asarray(p_dh), p_base_link, atol=2e-5)  # float32 FK


def test_fk_matches_mjcf_sites_200_random_poses(model):
    """TCP and flange: DH FK (float64) == MJCF sites to 1e-6 m and 1e-6 in rotation matrix
    entries."""
    d = mujoco.MjData(model)
    qs = np.random.default_rng(0).uniform(-np.pi, np.pi, (200, 6))
    with jax.enable_x64(True):
        tcp = jax.jit(jax.vmap(K.fk))(jnp.asarray(qs, jnp.float64))
        flange = jax.jit(jax.vmap(K.flange_fk))(jnp.asarray(qs, jnp.float64))
        R_tcp = np.asarray(jax.vmap(K.quat_to_mat)(tcp[1]))
        tcp, flange = jax.tree.map(np.asarray, (tcp, flange))
    for i, q in enumerate(qs):
        p, R = _site_pose(model, d, q, "tcp")
        pf, _ = _site_pose(model, d, q, "flange")
        assert np.abs(tcp[0][i] - p).max() < 1e-6
        assert np.abs(flange[0][i] - pf).max() < 1e-6
        assert np.abs(R_tcp[i] - R).max() < 1e-6


def test_quaternion_helpers_round_trip():
    q = K.quat_normalize(jnp.array([0.3, -0.5, 0.2, 0.7]))
    np.testing.assert_allclose(K.mat_to_quat(K.quat_to_mat(q)), q, atol=1e-6)
    r = K.quat_normalize(jnp.array([0.9, 0.1, -0.3, 0.2]))
    np.testing.assert_allclose(K.quat_slerp(q, r, 1.0), r, atol=1e-6)
    assert np.linalg.norm(K.quat_error(q, q)) < 1e-6
    # error of a known 0.3 rad rotation about z
    rz = K.quat_mul(jnp.array([np.cos(0.15), 0, 0, np.sin(0.15)]), q)
    np.testing.assert_allclose(K.quat_error(rz, q), [0, 0, 0.3], atol=1e-5)


def test_ik_round_trip_reachable():
    """Random reachable poses: IK from a warm start 0.2 rad away recovers the pose to < 0.1 mm / 1
    mrad."""
    rng = np.random.default_rng(1)
    q_true = rng.uniform([-2, -2.5, 0.5, -2.5, 0.5, -2], [2, -0.5, 2.5, 0.5, 2.5, 2], (32, 6))
    q0 = q_true + rng.uniform(-0.2, 0.2, q_true.shape)
    pos, quat = jax.vmap(K.fk)(jnp.asarray(q_true, jnp.float32))
    res = jax.jit(jax.vmap(lambda p, q, w: K.ik(p, q, w, iterations=20)))(
        pos, quat, jnp.asarray(q0)
    )
    assert float(res.pos_err.max()) < 1e-4
    assert float(res.rot_err.max()) < 1e-3
    assert not bool(res.clamped.any())


def test_ik_unreachable_is_flagged_and_finite():
    q0 = jnp.asarray([0.0, -1.3, 1.8, -0.5, 2.0, 0.0])
    _, quat = K.fk(q0)
    res = K.ik(jnp.array([1.0, 0.0, 0.2]), quat, q0, iterations=20)
    assert all(np.isfinite(np.asarray(x)).all() for x in res)
    assert bool(res.clamped)
    assert float(res.pos_err) > 0.3  # 1.0 m target, max reach ≈ 0.59 m + tool


def test_model_loads_on_mjx_jax(model):
    assert (model.nq, model.nv, model.nu) == (15, 14, 7)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert np.all(model.body_gravcomp[2:11] == 1.0)  # arm links + gripper bodies
    mx = mjx.put_model(model, impl="jax")
    np.testing.assert_allclose(mx.actuator_forcerange[:6, 1], [56, 56, 28, 12, 12, 12])


@pytest.mark.mjx
def test_mjx_step_matches_c_mujoco(model):
    """50 steps (0.1 s) from the home keyframe with a joint-space step command: MJX-JAX vs mj_step.

    Tolerance 1e-5 (float32 MJX vs float64 C; measured 1.5e-7, and 4e-16 with x64). A command that
    saturates the actuators (±56 Nm) differs by ~2e-3 rad: implicitfast treats clamped actuators
    differently.
    """
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, 0)
    d.ctrl[:6] += np.array([0.005, -0.005, 0.005, 0.01, -0.01, 0.01])  # below the force limits
    d.ctrl[6] = 0.02
    mx = mjx.put_model(model)
    dx = mjx.put_data(model, d)
    step = jax.jit(lambda dx: jax.lax.fori_loop(0, 50, lambda _, x: mjx.step(mx, x), dx))
    with jax.numpy_rank_promotion("allow"):  # MJX internals broadcast implicitly
        dx = step(dx)
    for _ in range(50):
        mujoco.mj_step(model, d)
    np.testing.assert_allclose(np.asarray(dx.qpos[:8]), d.qpos[:8], atol=1e-5)
    np.testing.assert_allclose(np.asarray(dx.qpos[8:11]), d.qpos[8:11], atol=1e-5)
    assert np.abs(d.qpos[:6] - model.key_qpos[0, :6]).max() > 1e-3  # it did move
