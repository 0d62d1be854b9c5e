"""Is a goal inside the UR3's reach? A host-side check run on configs before anything trains.

A goal counts as reachable when damped-least-squares IK (``kinematics.ik``), started from a
given joint configuration and run to convergence, puts the TCP within ``tol`` of it with the
requested tool orientation. Geometric bound for the message: the flange stays within about
0.587 m of the shoulder axis (computed from the DH table, docs/SOURCES.md), plus the 0.085 m
TCP offset.
"""

from __future__ import annotations

import jax
import numpy as np

from hdmpjax.robot import kinematics

SHOULDER = np.array([0.0, 0.0, 0.1519])
"""Shoulder-lift axis height d1 [m] above the base (UR3 DH table)."""
MAX_TCP_RADIUS = 0.587 + 0.085
"""Flange reach [m] from the shoulder plus the TCP offset: no TCP goal farther is reachable."""


class UnreachableGoal(ValueError):
    """A configured goal the UR3 cannot reach."""


def check_reachable(goals: dict[str, object], quat, q0, tol: float = 2e-3) -> None:
    """Raises ``UnreachableGoal`` naming the first goal (name -> xyz [m]) that IK cannot reach
    with orientation ``quat`` (wxyz) within ``tol`` [m], starting from joints ``q0``."""
    solve = jax.jit(lambda p: kinematics.ik(p, np.asarray(quat, np.float32), q0, iterations=200))
    for name, goal in goals.items():
        goal = np.asarray(goal, np.float64)
        if goal.shape != (3,) or not np.all(np.isfinite(goal)):
            raise UnreachableGoal(f"goal {name} must be 3 finite numbers (x, y, z) [m], got {goal}")
        result = jax.device_get(solve(np.asarray(goal, np.float32)))
        if float(result.pos_err) > tol:
            radius = float(np.linalg.norm(goal - SHOULDER))
            raise UnreachableGoal(
                f"goal {name} at {goal.tolist()} m is outside the UR3's reach with the tool "
                f"orientation {np.round(np.asarray(quat), 3).tolist()}: the nearest TCP found by "
                f"IK is {1e3 * float(result.pos_err):.1f} mm away (the goal is {radius:.3f} m "
                f"from the shoulder; no TCP goal beyond {MAX_TCP_RADIUS:.3f} m is reachable)"
            )
