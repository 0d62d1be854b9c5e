"""Reaching tasks of paper sec. V-A (improving a poor demo) and V-B (new targets), eq. 5.

    R = -r_tN - sum_t ( r_t + 1/2 xd R xd^T ) dt
    r_tN = w_goal |x(T) - g|,   r_t = w_path |xd|,   R = w_speed I

The immediate term is the path length rate, so a shorter path to the same end scores higher;
``x`` is the TCP position that the physics measures, not the DMP's reference.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
from jax import Array


@dataclasses.dataclass(frozen=True)
class ReachTask:
    """Where to end, when, and the weights of eq. 5."""

    num_steps: int = 400
    """Episode length in control steps (the demo's length)."""
    dt: float = 0.008
    """Control period [s] (125 Hz)."""
    segment_ends: tuple[int, ...] = (125, 275, 400)
    """Option boundaries of the hierarchical agent (the demo's three moves)."""
    target: tuple[float, ...] | None = None
    """Goal position [m]; None: the demonstration's end."""
    goal_weight: float = 10.0
    path_weight: float = 1.0
    speed_weight: float = 1e-2
    success_radius: float = 0.01
    """A reach counts as arrived within this distance [m]."""

    def reward_terms(self, goal: Array, t: Array, x: Array, xd: Array) -> dict[str, Array]:
        """Eq. 5 term by term for arriving at ``x`` with velocity ``xd`` at step ``t``."""
        speed2 = jnp.sum(xd**2)
        terminal = jnp.where(t == self.num_steps, jnp.linalg.norm(x - goal), 0.0)
        return {
            "terminal": -self.goal_weight * terminal,
            "path": -self.path_weight * jnp.sqrt(speed2 + 1e-12) * self.dt,
            "control": -0.5 * self.speed_weight * speed2 * self.dt,
        }

    def reward(self, goal: Array, t: Array, x: Array, xd: Array) -> Array:
        """Eq. 5: the sum of ``reward_terms``."""
        return sum(self.reward_terms(goal, t, x, xd).values())

    def distances(self, positions: Array, goal: Array) -> dict[str, Array]:
        """Final distance to the goal and path length of a (T + 1, D) path."""
        steps = jnp.linalg.norm(jnp.diff(positions, axis=0), axis=-1)
        return {"goal_dist": jnp.linalg.norm(positions[-1] - goal), "path_length": jnp.sum(steps)}


def time_to_goal(positions: np.ndarray, goal: np.ndarray, dt: float, radius: float) -> float:
    """First time [s] from which the path stays within ``radius`` of ``goal`` (inf if never)."""
    inside = np.linalg.norm(np.asarray(positions) - np.asarray(goal), axis=-1) <= radius
    if not inside[-1]:
        return float("inf")
    outside = np.nonzero(~inside)[0]
    first = 0 if outside.size == 0 else outside[-1] + 1
    return float(first * dt)
