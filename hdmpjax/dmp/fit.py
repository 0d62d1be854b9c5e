"""Fitting a DMP to a demonstration: forcing targets (paper eq. 4) and the RBF regressor.

The network regressor (the actor MLP of the phase) is ``hdmpjax.rl.regression.fit_mlp``.

    f_target(s) = (tau dv/dt - K (g - x) + D v) / (g - x0),  v = tau dx/dt, x0 = x(0), g = x(T)

The derivatives depend on the integrator the DMP will run with (``transformation.INTEGRATORS``),
a property of the fit (``RBFDMP.integrator``):

* ``"rk4"`` (the default of ``fit_rbf``): the continuous system. Velocities and accelerations are
  second-order central differences of the demo (``jnp.gradient``, one-sided at the ends), one
  target per sample at its phase ``s(t_n)``. Integrated with fourth-order Runge-Kutta, one fit
  runs at any step: on the committed demos and a 3-D detour (50 RBFs) it reproduces the demo to
  0.012-0.024 mm at the demo's step, at 1 ms and at twice the step alike. Central differences
  were chosen over a cubic spline (0.003-0.007 mm, but a tridiagonal solve per fit) and
  five-point stencils (no better: the 50 RBFs limit the fit) as the simplest that meets 0.1 mm.
* ``"euler"``: the finite differences that the semi-implicit Euler integrator of
  ``transformation.step`` inverts exactly: backward velocities ``xd_n = (x_n - x_{n-1}) / dt``
  and accelerations ``(xd_{n+1} - xd_n) / dt``. Exact at the demo's step only (~0.7 mm off at
  1 ms); the RL experiments, which run at their control step, use it. Target ``n`` belongs to
  the phase ``s_n`` of the step ``n -> n+1``: evaluating it one step ahead (a known library bug)
  costs about 10x in accuracy.
"""

from __future__ import annotations

import functools

import chex
import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array

from hdmpjax.dmp import canonical, forcing, transformation
from hdmpjax.dmp.transformation import DMPSystem


@struct.dataclass
class DMPTask:
    """Where a DMP starts and ends, and how long it lasts (fitted from a demonstration)."""

    x0: Array  # (D,) start
    g: Array  # (D,) goal
    tau: Array  # () duration in seconds
    scaled: Array  # (D,) bool, dimensions that take the (g - x0) scale
    xd0: Array  # (D,) initial velocity dx/dt
    reference: Array | None = None
    """(D,) the demonstration's ``g - x0``: under the ``rotated`` formulation a new goal turns and
    stretches the forcing term by the map from this span to the new ``g - x0``."""


def task_from_positions(
    positions: Array, dt: float, min_amplitude: float = 0.01, xd0: Array | None = None
) -> DMPTask:
    """The DMP task of a (T, D) trajectory: ``x0 = x(0)``, ``g = x(T)``, ``tau = (T - 1) dt``.

    AssertionError (``chex``) if ``positions`` is not 2-D (a (T,) path must be given as (T, 1)).
    """
    positions = jnp.asarray(positions)
    chex.assert_rank(positions, 2)
    x0, g = positions[0], positions[-1]
    return DMPTask(
        x0=x0,
        g=g,
        tau=jnp.asarray((positions.shape[0] - 1) * dt, positions.dtype),
        scaled=jnp.abs(g - x0) >= min_amplitude,
        xd0=jnp.zeros_like(x0) if xd0 is None else jnp.asarray(xd0),
        reference=g - x0,
    )


def phases(system: DMPSystem, task: DMPTask, num_steps: int, dt: float) -> Array:
    """Phases ``s_n`` of steps ``n = 0 .. num_steps - 1`` (closed form of eq. 3)."""
    return canonical.phase(jnp.arange(num_steps) * dt, task.tau, system.alpha)


def forcing_target(
    system: DMPSystem, task: DMPTask, positions: Array, dt: float, integrator: str = "euler"
) -> Array:
    """Eq. 4 for a (T, D) trajectory at ``phases``: (T - 1, D) targets, one per Euler step
    (``integrator="euler"``), or (T, D), one per sample of the continuous system (``"rk4"``)."""
    x = jnp.asarray(positions)
    if integrator == "rk4":
        xd = jnp.gradient(x, dt, axis=0)
        xdd = jnp.gradient(xd, dt, axis=0)
    elif integrator == "euler":
        xd = jnp.concatenate([task.xd0[None], jnp.diff(x, axis=0) / dt], axis=0)  # (T, D)
        xdd = jnp.diff(xd, axis=0) / dt  # (T - 1, D)
        x, xd = x[:-1], xd[:-1]
    else:
        raise ValueError(
            f"unknown DMP integrator {integrator!r}; choose from {transformation.INTEGRATORS}"
        )
    tau = task.tau
    s = phases(system, task, x.shape[0], dt)[:, None]
    spring = system.K * (task.g[None] - x) - system.D * tau * xd
    if system.formulation == "pastor":
        spring = spring - system.K * (task.g - task.x0)[None] * s
    scale = transformation.forcing_scale(system, task.x0, task.g, task.scaled)
    return (tau**2 * xdd - spring) / scale[None]


def rollout_task(
    system: DMPSystem,
    task: DMPTask,
    forcing_fn,
    num_steps: int,
    dt: float,
    integrator: str = "rk4",
) -> Array:
    """Integrates ``forcing_fn`` over the task with ``integrator`` (the one it was fitted for:
    ``"euler"`` for ``fit_mlp``'s networks and ``fit_rbf(..., integrator="euler")``);
    returns (num_steps + 1, D) positions. Every formulation of ``system`` applies, ``rotated``
    with the task's fitted span as its reference (change ``task.g`` with ``task.replace(g=...)``
    and the forcing term follows the new span). ``RBFDMP.rollout`` picks the integrator itself."""
    return transformation.rollout(
        system, forcing_fn, task.x0, task.g, task.tau, task.scaled, num_steps, dt, task.xd0,
        task.reference, integrator,
    )  # fmt: skip


@struct.dataclass
class RBFDMP:
    """A DMP whose forcing term is a weighted normalised-RBF sum."""

    task: DMPTask
    basis: forcing.RBFBasis
    weights: Array  # (D, N)
    integrator: str = struct.field(pytree_node=False, default="rk4")
    """The integrator the weights were fitted for (``transformation.INTEGRATORS``)."""

    def forcing(self, s: Array) -> Array:
        return forcing.rbf_forcing(self.basis, self.weights, s)

    def rollout(self, system: DMPSystem, num_steps: int, dt: float) -> Array:
        """(num_steps + 1, D) positions at step ``dt`` (any step for an ``rk4`` fit; the
        demo's own step for an ``euler`` one), with the fitted integrator."""
        return rollout_task(system, self.task, self.forcing, num_steps, dt, self.integrator)


@functools.partial(jax.jit, static_argnames=("num_basis", "integrator"))
def fit_rbf(
    system: DMPSystem,
    positions: Array,
    dt: float,
    num_basis: int = 50,
    ridge: float = 1e-8,
    integrator: str = "rk4",
) -> RBFDMP:
    """Least-squares RBF weights for a (T, D) demonstration sampled every ``dt`` (ridge-
    regularised normal equations) for ``integrator``: ``"rk4"`` fits the continuous system and
    runs at any step, ``"euler"`` is exact at ``dt`` only (module docstring). Compiled once per
    shape, ``num_basis`` and integrator."""
    targets = positions.shape[0] - (integrator == "euler")
    if num_basis > targets:
        raise ValueError(
            f"num_basis={num_basis} exceeds the {targets} forcing targets of a "
            f"{positions.shape[0]}-sample demonstration: the weights would be underdetermined and "
            "oscillate between the samples; use fewer basis functions or a denser demonstration"
        )
    task = task_from_positions(positions, dt, system.min_amplitude)
    target = forcing_target(system, task, positions, dt, integrator)
    basis = forcing.make_basis(num_basis, system.alpha)
    s = phases(system, task, target.shape[0], dt)
    phi = jax.vmap(lambda si: forcing.features(basis, si))(s)  # (targets, N)
    gram = phi.T @ phi + ridge * jnp.eye(num_basis)
    weights = jnp.linalg.solve(gram, phi.T @ target).T
    return RBFDMP(task=task, basis=basis, weights=weights, integrator=integrator)


@functools.partial(jax.jit, static_argnames=("num_basis", "integrator"))
def fit_rbf_batch(
    system: DMPSystem,
    positions: Array,
    dt: float,
    num_basis: int = 50,
    ridge: float = 1e-8,
    integrator: str = "rk4",
) -> RBFDMP:
    """``fit_rbf`` of a (B, T, D) batch of demonstrations of one length in one compiled call
    (``vmap``); every leaf of the returned ``RBFDMP`` has a leading batch axis."""
    return jax.vmap(lambda p: fit_rbf(system, p, dt, num_basis, ridge, integrator))(positions)


def reproduction_rmse(
    system: DMPSystem, fitted: RBFDMP, positions: Array, dt: float, run_dt: float
) -> float:
    """RMSE [m] between a (T, D) demonstration sampled every ``dt`` and ``fitted`` integrated
    at ``run_dt``, compared at the demonstration's samples; ``run_dt`` must divide ``dt`` or be
    a whole multiple of it (e.g. 1 ms for a 125 Hz demo, or twice its step)."""
    positions = np.asarray(positions)
    n = positions.shape[0] - 1
    ratio = dt / run_dt
    if abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1:
        k = round(ratio)
        path = np.asarray(fitted.rollout(system, n * k, run_dt))[::k]
        return rmse(path, positions)
    ratio = run_dt / dt
    if abs(ratio - round(ratio)) < 1e-6:
        k = round(ratio)
        path = np.asarray(fitted.rollout(system, n // k, run_dt))
        return rmse(path, positions[: (n // k) * k + 1 : k])
    raise ValueError(f"run_dt={run_dt} neither divides the demo's step {dt} nor is a multiple")


def rmse(a: Array, b: Array) -> float:
    """Root-mean-square Euclidean distance between two (T, D) trajectories."""
    return float(np.sqrt(np.mean(np.sum((np.asarray(a) - np.asarray(b)) ** 2, axis=-1))))
