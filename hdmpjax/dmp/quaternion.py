"""Orientation DMP on unit quaternions (Ude, Nemec, Petric, Morimoto, "Orientation in Cartesian
space dynamic movement primitives", ICRA 2014).

Quaternions are (w, x, y, z), as in ``hdmpjax.geometry``. With ``eta = tau * omega`` the scaled
angular velocity (world frame) and ``s`` the phase of ``hdmpjax.dmp.canonical``:

    tau * deta/dt = K * 2 log(g * conj(q)) - D * eta + f(s)
    tau * dq/dt   = 1/2 eta * q
    tau * ds/dt   = -alpha s

``2 log(p)`` is the rotation vector of ``p``, taken on the shortest arc (``p`` and ``-p`` are
one rotation), and ``f(s) = features(basis, s) @ weights.T`` the RBF sum of
``hdmpjax.dmp.forcing`` with 3 components. ``f`` is unscaled, as the repo's ``"unscaled"``
position formulation: Ude's optional diagonal scaling by ``2 log(g * conj(q0))`` is left out, so
the shape keeps its world units under a new goal and does not vanish when a demo ends at its
start orientation. ``system.formulation`` is ignored; ``K``, ``D`` and ``alpha`` are used.

Integration, Ude's exponential map with a semi-implicit Euler step (forcing at ``s_n``):

    eta_{n+1} = eta_n + dt / tau * (K * 2 log(g * conj(q_n)) - D * eta_n + f(s_n))
    q_{n+1}   = exp(dt / (2 tau) * eta_{n+1}) * q_n

The exponential of a 3-vector is a unit quaternion, so ``|q|`` drifts by rounding only (float32:
9e-6 after 20000 steps turning 300 rad); the rollout renormalises ``q`` every step to stop it.
The fit inverts exactly these differences, as ``fit.forcing_target(..., integrator="euler")``
does for positions: ``omega_{n+1} = 2 log(q_{n+1} * conj(q_n)) / dt`` (the rotation that takes
``q_n`` to ``q_{n+1}``; ``omega_0 = 0``, from rest) and

    f_n = tau^2 (omega_{n+1} - omega_n) / dt - K * 2 log(g * conj(q_n)) + D * tau * omega_n,

so a forcing term equal to its targets reproduces the demo exactly at its step. This pair was
chosen over central-difference targets with the same integrator as the one that reproduces a
demo best at its own step (50 RBFs, float32: a 125 Hz synthetic turn 5e-7 rad RMSE against
2.3e-3; the UR3 pick-and-place demos 3.8e-5 / 2.5e-4 against 1.1e-3 / 1.0e-3, there the RBFs'
limit). Like the positions' Euler fit it is exact at the fitted step only: run at 1 ms or at
twice the step it is O(dt) off (1.0-2.3 mrad RMSE on the same demos).
"""

from __future__ import annotations

import functools

import chex
import jax
import jax.numpy as jnp
from flax import struct
from jax import Array

from hdmpjax.dmp import canonical, forcing
from hdmpjax.dmp.transformation import DMPSystem

DEFAULT_SYSTEM = DMPSystem()
"""The default constants (``K = 100``, ``D = 20``, ``alpha = -ln 0.01``)."""


def quat_mul(p: Array, q: Array) -> Array:
    """Hamilton product ``p * q`` of (..., 4) quaternions (w, x, y, z)."""
    pw, pv, qw, qv = p[..., :1], p[..., 1:], q[..., :1], q[..., 1:]
    w = pw * qw - jnp.sum(pv * qv, axis=-1, keepdims=True)
    return jnp.concatenate([w, pw * qv + qw * pv + jnp.cross(pv, qv)], axis=-1)


def quat_conj(q: Array) -> Array:
    """Conjugate (the inverse of a unit quaternion): (w, -x, -y, -z)."""
    return jnp.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def _safe_norm(v: Array) -> tuple[Array, Array]:
    """``|v|`` over the last axis and whether it is nonzero, with a finite gradient at 0."""
    n2 = jnp.sum(v**2, axis=-1, keepdims=True)
    nonzero = n2 > 0.0
    return jnp.where(nonzero, jnp.sqrt(jnp.where(nonzero, n2, 1.0)), 0.0), nonzero


def quat_log(q: Array) -> Array:
    """(..., 3) logarithm ``theta / 2 * axis`` of (..., 4) unit quaternions on the shortest arc
    (``q`` with ``w < 0`` is taken as ``-q``, so ``log(-q) = log(q)`` and ``|2 log q| <= pi``).
    The half-angle is ``atan2(|v|, w)``, accurate near the identity in float32, where
    ``arccos(w)`` is not."""
    q = jnp.where(q[..., :1] < 0.0, -q, q)
    n, nonzero = _safe_norm(q[..., 1:])
    scale = jnp.where(nonzero, jnp.arctan2(n, q[..., :1]) / jnp.where(nonzero, n, 1.0), 1.0)
    return scale * q[..., 1:]


def quat_exp(r: Array) -> Array:
    """(..., 4) exponential ``(cos|r|, sin|r| r / |r|)`` of (..., 3) vectors (inverse of
    ``quat_log`` for ``|r| <= pi / 2``); a unit quaternion for every ``r``."""
    n, _ = _safe_norm(r)
    return jnp.concatenate([jnp.cos(n), jnp.sinc(n / jnp.pi) * r], axis=-1)


def angle_between(p: Array, q: Array) -> Array:
    """(...) rotation angle [rad] between unit quaternions, ``2 arccos|<p, q>|`` computed as
    ``2 |log(p * conj(q))|`` (accurate for small angles in float32)."""
    return 2.0 * _safe_norm(quat_log(quat_mul(p, quat_conj(q))))[0][..., 0]


def make_continuous(quats: Array) -> Array:
    """(T, 4) quaternions normalised and sign-continuous: ``q_n -> -q_n`` wherever
    ``<q_n, q_{n-1}> < 0`` (the double cover), the first one kept."""
    quats = quats / jnp.linalg.norm(quats, axis=-1, keepdims=True)
    flips = jnp.where(jnp.sum(quats[1:] * quats[:-1], axis=-1) < 0.0, -1.0, 1.0)
    signs = jnp.concatenate([jnp.ones((1,), quats.dtype), jnp.cumprod(flips).astype(quats.dtype)])
    return quats * signs[:, None]


@struct.dataclass
class QuatDMP:
    """An orientation DMP with an RBF forcing term; change the goal with ``replace(g=...)``."""

    q0: Array  # (4,) start orientation
    g: Array  # (4,) goal orientation
    tau: Array  # () duration in seconds
    basis: forcing.RBFBasis
    weights: Array  # (3, N)
    system: DMPSystem = DEFAULT_SYSTEM
    """``K``, ``D`` and ``alpha`` (the formulation is ignored: always unscaled)."""

    def forcing(self, s: Array) -> Array:
        return forcing.rbf_forcing(self.basis, self.weights, s)

    def rollout(self, num_steps: int, dt: float) -> Array:
        """(num_steps + 1, 4) unit quaternions from ``q0`` at rest, the start included, by the
        exponential-map Euler step of the module docstring (exact reproduction at the fitted
        step). ``g`` is normalised first. ``vmap`` over any leaf (goals, weights, tau)."""
        chex.assert_shape([self.q0, self.g], (4,))
        chex.assert_rank(self.weights, 2)
        chex.assert_axis_dimension(self.weights, 0, 3)
        system, tau = self.system, self.tau
        g = self.g / jnp.linalg.norm(self.g)

        def body(carry, _):
            q, eta, s = carry
            error = 2.0 * quat_log(quat_mul(g, quat_conj(q)))
            eta = eta + dt / tau * (system.K * error - system.D * eta + self.forcing(s))
            q = quat_mul(quat_exp(0.5 * dt / tau * eta), q)
            q = q / jnp.linalg.norm(q)  # rounding drift only
            return (q, eta, canonical.phase_step(s, dt, tau, system.alpha)), q

        init = (self.q0, jnp.zeros(3, self.q0.dtype), jnp.ones((), self.q0.dtype))
        _, qs = jax.lax.scan(body, init, length=num_steps)
        return jnp.concatenate([self.q0[None], qs], axis=0)


def forcing_target(system: DMPSystem, quats: Array, g: Array, tau: Array, dt: float) -> Array:
    """(T - 1, 3) targets ``f_n`` of a sign-continuous (T, 4) demo, one per Euler step ``n ->
    n + 1`` at the phase ``s_n`` (the exact inverse of ``QuatDMP.rollout``, module docstring)."""
    omega = 2.0 * quat_log(quat_mul(quats[1:], quat_conj(quats[:-1]))) / dt  # omega_1 .. omega_T-1
    omega = jnp.concatenate([jnp.zeros((1, 3), quats.dtype), omega], axis=0)  # from rest
    error = 2.0 * quat_log(quat_mul(g[None], quat_conj(quats[:-1])))
    alpha = tau**2 * jnp.diff(omega, axis=0) / dt
    return alpha - system.K * error + system.D * tau * omega[:-1]


@functools.partial(jax.jit, static_argnames=("num_basis",))
def fit_quaternion_dmp(
    quats: Array,
    dt: float,
    num_basis: int = 50,
    ridge: float = 1e-8,
    system: DMPSystem = DEFAULT_SYSTEM,
) -> QuatDMP:
    """Ridge least-squares RBF weights (as ``fit.fit_rbf``) of a (T, 4) demo of unit
    quaternions sampled every ``dt``, made sign-continuous first; ``q0 = q(0)``, ``g = q(T)``,
    ``tau = (T - 1) dt``. Compiled once per shape and ``num_basis``.

    Raises:
      AssertionError (``chex``): ``quats`` is not (T, 4).
      ValueError: ``num_basis`` exceeds the T - 1 forcing targets.
    """
    quats = jnp.asarray(quats)
    chex.assert_rank(quats, 2)
    chex.assert_axis_dimension(quats, 1, 4)
    if num_basis > quats.shape[0] - 1:
        raise ValueError(
            f"num_basis={num_basis} exceeds the {quats.shape[0] - 1} forcing targets of a "
            f"{quats.shape[0]}-sample demonstration; use fewer basis functions"
        )
    quats = make_continuous(quats)
    tau = jnp.asarray((quats.shape[0] - 1) * dt, quats.dtype)
    target = forcing_target(system, quats, quats[-1], tau, dt)
    basis = forcing.make_basis(num_basis, system.alpha)
    s = canonical.phase(jnp.arange(target.shape[0]) * dt, tau, system.alpha)
    phi = jax.vmap(lambda si: forcing.features(basis, si))(s)  # (T - 1, N)
    gram = phi.T @ phi + ridge * jnp.eye(num_basis)
    weights = jnp.linalg.solve(gram, phi.T @ target).T
    return QuatDMP(q0=quats[0], g=quats[-1], tau=tau, basis=basis, weights=weights, system=system)
