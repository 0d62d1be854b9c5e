"""The via-point task of paper sec. IV (Fig. 3), reward eq. 6 plus eq. 5's terminal term.

    R = -sum_t [ 10 (C1(t) + C2(t)) + 1e-2 xd xd^T ] - 10 |x(T) - x_goal|
    C1(t) = delta(t - 20) |x - p1|,   C2(t) = delta(t - 55) |x - p2|

with ``p1 = (-0.075, -0.1, 0.1)``, ``p2 = (-0.175, 0, 0.05)``, steps of 10 ms and a 100-step
episode. The integral is a sum over steps times ``dt``: the via-point deltas integrate to point
costs, the speed term to ``1e-2 sum_t |xd_t|^2 dt`` (xd in m/s). Eq. 6 has no terminal
term; without one a meta-controller may move the destination at will, so eq. 5's ``r_tN``
is the distance from the demonstration's end.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
from jax import Array


@dataclasses.dataclass(frozen=True)
class ViaPointTask:
    """Where and when the trajectory must pass, and the reward weights."""

    via_points: tuple[tuple[float, ...], ...] = ((-0.075, -0.1, 0.1), (-0.175, 0.0, 0.05))
    """Via-points p1, p2 [m]."""
    via_steps: tuple[int, ...] = (20, 55)
    """Steps at which each via-point must be passed."""
    num_steps: int = 100
    """Episode length in steps."""
    dt: float = 0.01
    """Step [s]."""
    via_weight: float = 10.0
    speed_weight: float = 1e-2
    goal_weight: float = 10.0

    @property
    def segment_ends(self) -> tuple[int, ...]:
        """Option boundaries of the hierarchical agent: each via-point, then the destination."""
        return (*self.via_steps, self.num_steps)

    def reward_terms(self, goal: Array, t: Array, x: Array, xd: Array) -> dict[str, Array]:
        """Extrinsic reward of arriving at ``x`` (velocity ``xd``) at step ``t``, term by term."""
        points = jnp.asarray(self.via_points)
        steps = jnp.asarray(self.via_steps)
        dist = jnp.linalg.norm(x[None] - points, axis=-1)
        via = jnp.sum(jnp.where(steps == t, dist, 0.0))
        terminal = jnp.where(t == self.num_steps, jnp.linalg.norm(x - goal), 0.0)
        return {
            "via": -self.via_weight * via,
            "control": -self.speed_weight * jnp.sum(xd**2) * self.dt,
            "terminal": -self.goal_weight * terminal,
        }

    def reward(self, goal: Array, t: Array, x: Array, xd: Array) -> Array:
        """The sum of ``reward_terms``."""
        return sum(self.reward_terms(goal, t, x, xd).values())

    def distances(self, positions: Array, goal: Array) -> dict[str, Array]:
        """Distances [m] of a (T + 1, D) path to each via-point at its step and to the goal."""
        out = {
            f"via{i + 1}_dist": jnp.linalg.norm(positions[step] - jnp.asarray(p))
            for i, (p, step) in enumerate(zip(self.via_points, self.via_steps, strict=True))
        }
        out["goal_dist"] = jnp.linalg.norm(positions[-1] - goal)
        return out
