"""Canonical system of a discrete DMP (paper eq. 3).

    tau * ds/dt = -alpha * s,   s(0) = 1   =>   s(t) = exp(-alpha * t / tau)

The phase replaces time in the forcing term, so a DMP can be slowed down or sped up by
changing ``tau`` alone. ``alpha`` is chosen so that the phase has decayed to ``s_end`` when
``t = tau``; ``alpha = -ln(0.01) ~ 4.6`` makes the forcing term vanish at the end of the
movement (a decay of 1, as some libraries use, leaves s = 0.37 at t = T).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
from jax import Array


def alpha_for_final_phase(s_end: float = 0.01) -> float:
    """Decay constant that gives ``s(tau) = s_end``: ``alpha = -ln(s_end)``."""
    if not 0.0 < s_end < 1.0:
        raise ValueError(f"final phase must lie in (0, 1), got {s_end}")
    return -math.log(s_end)


def phase(t: Array | float, tau: Array | float, alpha: float) -> Array:
    """Closed-form phase ``s(t) = exp(-alpha t / tau)`` (solution of eq. 3)."""
    return jnp.exp(-alpha * jnp.asarray(t) / tau)


def phase_step(s: Array, dt: float, tau: Array | float, alpha: float) -> Array:
    """Advances the phase by ``dt`` exactly: ``s * exp(-alpha dt / tau)``."""
    return s * jnp.exp(-alpha * dt / tau)
