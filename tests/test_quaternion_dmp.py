"""Orientation DMP on unit quaternions (``hdmpjax.dmp.quaternion``): conventions, unit norm,
reproduction, convergence, goal changes, vmap and the double cover. Measured values (float32,
CPU) are given beside each bound."""

from pathlib import Path

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hdmpjax.demo.user import load_any
from hdmpjax.dmp import quaternion as quat
from hdmpjax.dmp.transformation import DMPSystem

DT = 1.0 / 125.0
DEMOS = Path(__file__).resolve().parents[1] / "experiments" / "demos"


def orientation_demo(num: int = 201) -> np.ndarray:
    """A 1.6 s, 125 Hz turn of 0.94 rad: yaw / pitch / roll min-jerk profiles with a detour,
    at rest at both ends; (num, 4) quaternions (w, x, y, z)."""
    u = np.linspace(0.0, 1.0, num)
    mj = 10 * u**3 - 15 * u**4 + 6 * u**5
    bump = np.sin(np.pi * mj)
    ypr = np.stack([0.6 * mj + 0.3 * bump, -0.4 * mj + 0.2 * bump**2, 0.5 * mj], -1)
    return Rotation.from_euler("ZYX", ypr).as_quat(scalar_first=True)


def angles(a, b) -> np.ndarray:
    return np.asarray(quat.angle_between(jnp.asarray(a, jnp.float32), jnp.asarray(b, jnp.float32)))


def test_helpers_follow_scipy_with_w_first():
    """Hamilton product = composition, ``2 log`` = rotation vector, ``exp`` its inverse, the
    angle = ``2 arccos|<p, q>|``; ``log(-q) = log(q)`` (shortest arc)."""
    rng = np.random.default_rng(0)
    p, q = Rotation.random(16, rng), Rotation.random(16, rng)
    pj = jnp.asarray(p.as_quat(scalar_first=True), jnp.float32)
    qj = jnp.asarray(q.as_quat(scalar_first=True), jnp.float32)
    pq = (p * q).as_quat(scalar_first=True)
    got = np.asarray(quat.quat_mul(pj, qj))
    np.testing.assert_allclose(np.abs(np.sum(got * pq, axis=1)), 1.0, atol=3e-7)  # 5.9e-8
    np.testing.assert_allclose(2 * np.asarray(quat.quat_log(pj)), p.as_rotvec(), atol=6e-7)
    np.testing.assert_allclose(np.asarray(quat.quat_log(-pj)), np.asarray(quat.quat_log(pj)))
    back = np.asarray(quat.quat_exp(quat.quat_log(pj)))
    np.testing.assert_allclose(np.abs(np.sum(back * np.asarray(pj), axis=1)), 1.0, atol=5e-7)
    want = 2 * np.arccos(np.abs(np.sum(p.as_quat() * q.as_quat(), axis=1)))
    np.testing.assert_allclose(angles(pj, qj), want, atol=1e-6)  # measured 3.7e-7


def test_rollout_keeps_unit_norm_over_a_long_spin():
    """20000 steps (160 s) spinning 300 rad: |q| - 1 stays within 1e-6 (measured 1.2e-7; without
    the per-step renormalisation the exponential map alone drifts to 8.6e-6)."""
    fitted = quat.fit_quaternion_dmp(orientation_demo(), DT)
    spin = fitted.replace(weights=200.0 * fitted.weights, tau=jnp.asarray(20.0))
    qs = spin.rollout(20000, DT)
    chex.assert_shape(qs, (20001, 4))
    assert qs.dtype == jnp.float32
    assert float(jnp.max(jnp.abs(jnp.linalg.norm(qs, axis=1) - 1.0))) < 1e-6
    assert float(jnp.sum(quat.angle_between(qs[1:], qs[:-1]))) > 200.0  # a hard case


def test_reproduces_a_synthetic_orientation_demo():
    """The step-exact targets reproduce the demo at its step: RMSE <= 2e-6 rad, max <= 1e-5
    (measured 5.6e-7 and 3.1e-6, float32)."""
    demo = orientation_demo()
    fitted = quat.fit_quaternion_dmp(jnp.asarray(demo), DT, num_basis=50)
    chex.assert_shape(fitted.weights, (3, 50))
    qs = fitted.rollout(demo.shape[0] - 1, DT)
    chex.assert_shape(qs, demo.shape)
    err = angles(qs, demo)
    assert np.sqrt(np.mean(err**2)) <= 2e-6
    assert err.max() <= 1e-5


@pytest.mark.parametrize(
    ("name", "rmse_bound", "max_bound"),
    [("ur3_pickplace_case1.npz", 1e-4, 5e-4), ("ur3_pickplace_case2.npz", 1e-3, 4e-3)],
)
def test_reproduces_the_ur3_pickplace_orientations(name, rmse_bound, max_bound):
    """The 10.8 s, 125 Hz demos (``Demonstration.orientation``: (T, 4) unit quaternions) with
    50 RBFs: measured RMSE 3.8e-5 / 2.5e-4 rad and max 1.7e-4 / 1.3e-3 (case1 / case2), the 50
    basis functions' limit (100 give 1.4e-5 / 3.6e-5)."""
    demo = load_any(DEMOS / name, None)
    q = np.asarray(demo.orientation)
    fitted = quat.fit_quaternion_dmp(jnp.asarray(q), float(demo.dt), num_basis=50)
    err = angles(fitted.rollout(q.shape[0] - 1, float(demo.dt)), q)
    assert np.sqrt(np.mean(err**2)) <= rmse_bound
    assert err.max() <= max_bound


def test_zero_forcing_converges_to_the_goal_along_the_geodesic():
    """From rest 2.5 rad away, tau = 1 s, dt = 5 ms: the angle to the goal never grows
    (critical damping), the path stays on the geodesic (the rotation vector from q0 keeps its
    axis) and after 250 steps the angle is < 1e-3 rad (measured 2.5e-4)."""
    rng = np.random.default_rng(1)
    q0 = Rotation.random(random_state=rng)
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    g = Rotation.from_rotvec(2.5 * axis) * q0
    basis = quat.fit_quaternion_dmp(orientation_demo(), DT).basis
    free = quat.QuatDMP(
        q0=jnp.asarray(q0.as_quat(scalar_first=True), jnp.float32),
        g=jnp.asarray(g.as_quat(scalar_first=True), jnp.float32),
        tau=jnp.asarray(1.0),
        basis=basis,
        weights=jnp.zeros((3, 50)),
    )
    qs = free.rollout(250, 0.005)
    to_goal = angles(qs, np.broadcast_to(np.asarray(free.g), qs.shape))
    assert np.all(np.diff(to_goal) <= 1e-6)
    assert to_goal[-1] < 1e-3
    moved = 2 * np.asarray(quat.quat_log(quat.quat_mul(qs, quat.quat_conj(free.q0[None]))))
    off_axis = moved - (moved @ axis)[:, None] * axis[None]
    assert np.abs(off_axis).max() < 2e-6  # measured 3.9e-7


def test_a_new_goal_is_reached_smoothly_whichever_its_sign():
    """The goal turned by 0.54 rad: after the demo's 200 steps the angle to it is < 3e-3 rad
    (measured 7.2e-4); no step turns more than twice the demo's largest (measured 1.2x) and the
    angular velocity changes by < 0.3 rad/s a step (measured 0.12, the spring's response to the
    goal step at the start; the demo's 0.03). ``-g`` is the same goal: the same rollout."""
    demo = orientation_demo()
    fitted = quat.fit_quaternion_dmp(jnp.asarray(demo), DT)
    turn = jnp.asarray(Rotation.from_rotvec([0.3, -0.4, 0.2]).as_quat(scalar_first=True))
    goal = quat.quat_mul(turn.astype(jnp.float32), fitted.g)
    qs = fitted.replace(g=goal).rollout(200, DT)
    assert float(quat.angle_between(qs[-1], goal)) < 3e-3
    assert float(quat.angle_between(qs[-1], fitted.g)) > 0.5  # it did not go to the old goal
    steps, demo_steps = angles(qs[1:], qs[:-1]), angles(demo[1:], demo[:-1])
    assert steps.max() < 2.0 * demo_steps.max()
    omega = 2 * np.asarray(quat.quat_log(quat.quat_mul(qs[1:], quat.quat_conj(qs[:-1])))) / DT
    assert np.abs(np.diff(omega, axis=0)).max() < 0.3
    flipped = fitted.replace(g=-goal).rollout(200, DT)
    np.testing.assert_array_equal(np.asarray(flipped), np.asarray(qs))  # negation is exact


def test_vmap_over_goals_equals_a_loop():
    fitted = quat.fit_quaternion_dmp(jnp.asarray(orientation_demo()), DT)
    turns = Rotation.from_rotvec(0.3 * np.random.default_rng(2).normal(size=(4, 3)))
    turns = jnp.asarray(turns.as_quat(scalar_first=True), jnp.float32)
    goals = quat.quat_mul(turns, fitted.g[None])
    one = lambda g: fitted.replace(g=g).rollout(200, DT)  # noqa: E731
    batched = jax.vmap(one)(goals)
    looped = jnp.stack([one(g) for g in goals])
    chex.assert_shape(batched, (4, 201, 4))
    np.testing.assert_allclose(np.asarray(batched), np.asarray(looped), atol=1e-6)


def test_a_demo_that_flips_sign_midway_fits_as_the_continuous_one():
    """q and -q are one orientation: a demo with its second half (and a lone sample) negated
    gives the same weights and goal (bitwise: negation is exact) and the demo's rollout, sign
    included (measured 1.1e-6 off, as the continuous demo's)."""
    demo = orientation_demo()
    flipped = demo.copy()
    flipped[100:] *= -1.0
    flipped[40] *= -1.0
    assert np.sum(flipped[100] * flipped[99]) < 0  # a real jump in the raw data
    same = quat.fit_quaternion_dmp(jnp.asarray(demo), DT)
    got = quat.fit_quaternion_dmp(jnp.asarray(flipped), DT)
    np.testing.assert_array_equal(np.asarray(got.weights), np.asarray(same.weights))
    np.testing.assert_array_equal(np.asarray(got.g), np.asarray(same.g))
    qs = got.rollout(200, DT)
    np.testing.assert_allclose(np.asarray(qs), demo, atol=4e-6)  # sign-continuous, demo's sign


def test_bad_demonstrations_are_refused():
    with pytest.raises(ValueError, match="num_basis=300 exceeds the 200 forcing targets"):
        quat.fit_quaternion_dmp(jnp.asarray(orientation_demo()), DT, num_basis=300)
    with pytest.raises(AssertionError):
        quat.fit_quaternion_dmp(jnp.asarray(orientation_demo()[:, 1:]), DT)


def test_fit_takes_the_system_constants():
    """``K``, ``D`` and ``alpha`` of the ``DMPSystem`` reach the fit and the rollout: other
    weights, the same step-exact reproduction (max 3e-5 rad, measured 9.7e-6)."""
    demo = orientation_demo()
    stiff = DMPSystem(K=400.0, D=40.0, alpha=3.0)
    fitted = quat.fit_quaternion_dmp(jnp.asarray(demo), DT, system=stiff)
    assert float(fitted.system.K) == 400.0
    err = angles(fitted.rollout(200, DT), demo)
    assert err.max() <= 3e-5
    default = quat.fit_quaternion_dmp(jnp.asarray(demo), DT)
    assert float(jnp.max(jnp.abs(fitted.weights - default.weights))) > 1.0
