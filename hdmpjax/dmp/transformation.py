"""Transformation system of a discrete DMP (paper eqs. 1-2) and its integration by ``lax.scan``.

Paper (default), with ``v = tau * dx/dt``:

    tau * dv/dt = K (g - x) - D v + (g - x0) f(s)          (1)
    tau * dx/dt = v                                         (2)

Also selectable:

* ``"unscaled"``  tau dv/dt = K (g - x) - D v + f(s)                         (Ijspeert et al. 2013,
  without the spatial scaling: the shape is kept in absolute units)
* ``"pastor"``    tau dv/dt = K (g - x) - D v - K (g - x0) s + K f(s)        (Pastor et al. 2009)

The paper's ``(g - x0)`` scaling degenerates when a coordinate's goal equals its start: the shape
of that coordinate is multiplied by zero and a lift at equal heights vanishes. The fit keeps a
per-dimension mask ``scaled`` (``|A| >= min_amplitude`` with ``A`` the demonstration's
``g - x0``) and uses a unit scale where it is False. A hard switch would be a cliff under a new
goal (a change ``delta`` of ``g - x0`` multiplies the shape by ``1 + delta / A`` just above the
threshold, by 1 just below), so when the demonstration's span ``A`` is known (``reference``) the
shape's factor blends smoothly: ``1 + w(|A|) delta / A``, with ``w`` a smoothstep from 0 at
``min_amplitude / 2`` to 1 at ``min_amplitude``. Above the threshold this is eq. 1 exactly, below
half of it the unit scale; the factor is continuous in ``A`` and bounded by
``1 + |delta| / min_amplitude``. At the demonstrated goal (``delta = 0``) nothing changes.

Two integrators (``INTEGRATORS``):

* ``"euler"``: semi-implicit (symplectic) Euler with the forcing term taken at the phase of the
  step being integrated, ``s_n``:

      v_{n+1} = v_n + dt / tau * (K (g - x_n) - D v_n + scale * f(s_n))
      x_{n+1} = x_n + dt / tau * v_{n+1}

  ``fit.forcing_target(..., integrator="euler")`` inverts exactly these finite differences, so a
  forcing term equal to its target reproduces the demonstration exactly, but only at the step it
  was fitted at (at another step the fit is off by O(dt): ~0.7 mm at 1 ms for a 125 Hz fit).
  The RL experiments run at their control step and use this one.
* ``"rk4"``: classical fourth-order Runge-Kutta of the continuous eqs. 1-3, the forcing term
  evaluated at the exact phases ``s(t)``, ``s(t + dt/2)``, ``s(t + dt)``. With the continuous
  targets of ``fit.forcing_target(..., integrator="rk4")`` one fit runs at any step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import chex
import jax
import jax.numpy as jnp
from flax import struct
from jax import Array

from hdmpjax.dmp import canonical

Formulation = Literal["paper", "unscaled", "pastor", "rotated"]
FORMULATIONS: tuple[str, ...] = ("paper", "unscaled", "pastor", "rotated")
INTEGRATORS: tuple[str, ...] = ("euler", "rk4")


@struct.dataclass
class DMPSystem:
    """Constants of one D-dimensional DMP; every field is traceable except the formulation."""

    K: float = 100.0
    """Spring constant of eq. 1."""
    D: float = 20.0
    """Damping of eq. 1; critical damping is ``2 sqrt(K)``."""
    alpha: float = 4.605170185988091
    """Canonical decay of eq. 3 (phase 0.01 at ``t = tau``)."""
    formulation: str = struct.field(pytree_node=False, default="paper")
    """One of ``FORMULATIONS``."""
    min_amplitude: float = 0.01
    """[m] ``|g - x0|`` of the demonstration at which ``paper`` scaling is fully on (module
    docstring); ``fit.task_from_positions`` sets the ``scaled`` mask with the same value."""


@struct.dataclass
class DMPState:
    """Integrator state of one DMP."""

    x: Array  # (D,) position
    v: Array  # (D,) scaled velocity, v = tau * dx/dt
    s: Array  # () phase, 1 -> 0


def _blend(amplitude: Array, threshold: float) -> Array:
    """Smoothstep of ``|A|`` from 0 at ``threshold / 2`` to 1 at ``threshold``."""
    u = jnp.clip(2.0 * jnp.abs(amplitude) / threshold - 1.0, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def forcing_scale(
    system: DMPSystem, x0: Array, g: Array, scaled: Array, reference: Array | None = None
) -> Array:
    """Multiplier of ``f`` in eq. 1 for each dimension: ``g - x0``, or where not ``scaled`` 1
    (without ``reference``) or the smooth blend of the module docstring (with the
    demonstration's span ``reference``)."""
    if system.formulation == "paper":
        if reference is None:
            return jnp.where(scaled, g - x0, 1.0)
        span = jnp.where(jnp.abs(reference) > 0.25 * system.min_amplitude, reference, 1.0)
        factor = 1.0 + _blend(reference, system.min_amplitude) * (g - x0 - reference) / span
        return jnp.where(scaled, g - x0, factor)
    if system.formulation in ("unscaled", "rotated"):
        return jnp.ones_like(x0)
    if system.formulation == "pastor":
        return jnp.full_like(x0, system.K)
    raise ValueError(f"unknown DMP formulation {system.formulation!r}; choose from {FORMULATIONS}")


def span_map(reference: Array, span: Array, moves: Array) -> Array:
    """(3, 3) ``S = |span| / |reference| R`` with ``R`` the smallest rotation taking the
    direction of ``reference`` onto that of ``span`` (Rodrigues); the identity where the
    demonstration did not move (``moves`` False) or the goal turned the displacement around."""
    n_ref = jnp.linalg.norm(reference)
    n = jnp.linalg.norm(span)
    a = reference / jnp.maximum(n_ref, 1e-9)
    b = span / jnp.maximum(n, 1e-9)
    v, c = jnp.cross(a, b), jnp.dot(a, b)
    vx = jnp.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]], dtype=a.dtype)
    rotation = jnp.eye(3, dtype=a.dtype) + vx + vx @ vx / jnp.maximum(1.0 + c, 1e-3)
    usable = moves & (c > -0.99)
    return jnp.where(usable, n / jnp.maximum(n_ref, 1e-9) * rotation, jnp.eye(3, dtype=a.dtype))


def acceleration(
    system: DMPSystem,
    x0: Array,
    g: Array,
    scaled: Array,
    state: DMPState,
    f: Array,
    reference: Array | None = None,
) -> Array:
    """Right-hand side of eq. 1, ``tau * dv/dt``; ``reference`` is the demonstration's
    ``g - x0`` ("rotated": the span map, without it that formulation is "unscaled"; "paper": the
    smooth amplitude blend)."""
    spring = system.K * (g - state.x) - system.D * state.v
    extra = -system.K * (g - x0) * state.s if system.formulation == "pastor" else 0.0
    if system.formulation == "rotated" and reference is not None:
        moves = jnp.any(scaled[:3])
        f = f.at[:3].set(span_map(reference[:3], (g - x0)[:3], moves) @ f[:3])
    return spring + extra + forcing_scale(system, x0, g, scaled, reference) * f


def step(
    system: DMPSystem,
    x0: Array,
    g: Array,
    tau: Array | float,
    scaled: Array,
    state: DMPState,
    f: Array,
    dt: float,
    reference: Array | None = None,
) -> DMPState:
    """One semi-implicit Euler step of eqs. 1-3 with the forcing value ``f = f(state.s)``."""
    v = state.v + dt / tau * acceleration(system, x0, g, scaled, state, f, reference)
    x = state.x + dt / tau * v
    s = canonical.phase_step(state.s, dt, tau, system.alpha)
    return DMPState(x=x, v=v, s=s)


def rk4_step(
    system: DMPSystem,
    x0: Array,
    g: Array,
    tau: Array | float,
    scaled: Array,
    state: DMPState,
    forcing: Callable[[Array], Array],
    dt: float,
    reference: Array | None = None,
) -> DMPState:
    """One classical Runge-Kutta step of eqs. 1-2 (``d(x, v)/dt = (v, tau dv/dt) / tau``), the
    forcing term ``forcing(s)`` taken at the stages' exact phases; the phase advances exactly."""
    half = canonical.phase_step(state.s, 0.5 * dt, tau, system.alpha)
    end = canonical.phase_step(state.s, dt, tau, system.alpha)
    f_half = forcing(half)  # the two middle stages share their phase: one evaluation

    def slope(x: Array, v: Array, s: Array, f: Array) -> tuple[Array, Array]:
        at = DMPState(x=x, v=v, s=s)
        return v / tau, acceleration(system, x0, g, scaled, at, f, reference) / tau

    k1 = slope(state.x, state.v, state.s, forcing(state.s))
    k2 = slope(state.x + 0.5 * dt * k1[0], state.v + 0.5 * dt * k1[1], half, f_half)
    k3 = slope(state.x + 0.5 * dt * k2[0], state.v + 0.5 * dt * k2[1], half, f_half)
    k4 = slope(state.x + dt * k3[0], state.v + dt * k3[1], end, forcing(end))
    x = state.x + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    v = state.v + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    return DMPState(x=x, v=v, s=end)


def rollout(
    system: DMPSystem,
    forcing: Callable[[Array], Array],
    x0: Array,
    g: Array,
    tau: Array | float,
    scaled: Array,
    num_steps: int,
    dt: float,
    xd0: Array | None = None,
    reference: Array | None = None,
    integrator: str = "rk4",
) -> Array:
    """Integrates one DMP for ``num_steps`` steps from rest (or from velocity ``xd0``).

    Args:
      system: DMP constants.
      forcing: ``f(s) -> (D,)``, e.g. ``forcing.rbf_forcing`` or a network, closed over its params.
      x0: (D,) start; g: (D,) goal; tau: temporal scale (the movement's duration).
      scaled: (D,) bool mask of the dimensions that take the ``(g - x0)`` scale.
      num_steps: static number of steps; dt: step in seconds.
      xd0: optional (D,) initial velocity dx/dt.
      reference: optional (D,) the demonstration's ``g - x0`` ("rotated" formulation).
      integrator: one of ``INTEGRATORS``, the one the forcing term was fitted for
        (``fit_rbf``'s default is ``"rk4"``; ``"euler"`` for ``step``-exact fits).

    Returns:
      (num_steps + 1, D) positions, the start included.

    Raises:
      AssertionError (``chex``): x0 is not (D,), g / scaled / xd0 / reference differ from its
        shape, or ``forcing`` returns a shape other than (D,) (which would broadcast silently).
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown DMP integrator {integrator!r}; choose from {INTEGRATORS}")
    xd0 = jnp.zeros_like(x0) if xd0 is None else xd0
    chex.assert_rank(x0, 1)
    given = [a for a in (reference,) if a is not None]
    chex.assert_equal_shape([x0, g, scaled, xd0, *given])
    init = DMPState(x=x0, v=tau * xd0, s=jnp.ones((), x0.dtype))

    def checked(s: Array) -> Array:
        f = forcing(s)
        chex.assert_shape(f, x0.shape, custom_message="forcing(s) must return one value per dim")
        return f

    def body(state: DMPState, _) -> tuple[DMPState, Array]:
        if integrator == "rk4":
            nxt = rk4_step(system, x0, g, tau, scaled, state, checked, dt, reference)
        else:
            nxt = step(system, x0, g, tau, scaled, state, checked(state.s), dt, reference)
        return nxt, nxt.x

    _, xs = jax.lax.scan(body, init, length=num_steps)
    return jnp.concatenate([x0[None], xs], axis=0)
