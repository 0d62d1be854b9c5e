"""Pre-training actors on a demonstration (paper sec. III-A and IV).

Each actor is regressed onto demonstration targets by minimising
``L = sum_s (f_target(s) - f(s))^2`` with Adam (paper: learning rate 1e-4, stability constant
1e-3, default betas). For the hierarchical agent the demonstration is cut at the option
boundaries: the sub-actor learns ``(s_k, g_k) -> f_target`` of every option (eq. 4 with that
option's start, goal and duration), the meta-actor learns ``s(t_k) -> x(t_{k+1})``, the
demonstrated position where option ``k`` ends.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jax import Array

from hdmpjax.dmp import fit
from hdmpjax.dmp.transformation import DMPSystem


class OptionTargets(NamedTuple):
    """Regression data for both actors, cut from one demonstration."""

    sub_inputs: Array  # (T, 1 + D): option phase, option goal
    sub_targets: Array  # (T, D): eq. 4 forcing targets
    scaled: Array  # (K, D) bool: option dimensions with |g - x0| >= min_amplitude
    meta_inputs: Array  # (K, 1): episode phase at each option start
    meta_targets: Array  # (K, D): demonstrated position at each option end
    spans: Array  # (K, D): the demonstration's g - x0 of each option


def option_targets(
    system: DMPSystem,
    positions: np.ndarray,
    dt: float,
    segment_ends: tuple[int, ...],
    min_amplitude: float = 0.01,
    goal_jitter: float = 0.0,
    copies: int = 1,
    seed: int = 0,
) -> OptionTargets:
    """Cuts a (T + 1, D) demonstration at ``segment_ends`` into per-option forcing targets.

    With ``copies > 1`` every option's samples repeat with the goal input jittered by a normal of
    std ``goal_jitter`` [m] and unchanged targets: under the ``(g - x0)`` scaling the forcing
    term is the movement's shape, independent of the goal, so the sub-actor must not read a new
    goal picked by the meta-controller as a cue to do something else.
    """
    rng = np.random.default_rng(seed)
    positions = np.asarray(positions)
    num_steps = positions.shape[0] - 1
    if segment_ends[-1] != num_steps:
        raise ValueError(
            f"the last option must end at the demonstration's last step ({num_steps}), "
            f"got segment_ends={segment_ends}"
        )
    inputs, targets, scaled, meta_inputs, spans = [], [], [], [], []
    start = 0
    for end in segment_ends:
        piece = positions[start : end + 1]
        xd0 = (positions[start] - positions[start - 1]) / dt if start > 0 else None
        task = fit.task_from_positions(piece, dt, min_amplitude, xd0)
        target = fit.forcing_target(system, task, piece, dt)
        s = fit.phases(system, task, target.shape[0], dt)
        for copy in range(copies):
            goal = np.broadcast_to(np.asarray(task.g)[None], (target.shape[0], task.g.shape[0]))
            if copy > 0:
                goal = goal + goal_jitter * rng.standard_normal(goal.shape)
            inputs.append(jnp.concatenate([s[:, None], jnp.asarray(goal, s.dtype)], axis=1))
            targets.append(target)
        scaled.append(task.scaled)
        spans.append(task.g - task.x0)
        meta_inputs.append(np.exp(-system.alpha * start / num_steps))
        start = end
    meta_targets = positions[np.array(segment_ends)]
    return OptionTargets(
        sub_inputs=jnp.concatenate(inputs),
        sub_targets=jnp.concatenate(targets),
        scaled=jnp.stack(scaled),
        meta_inputs=jnp.asarray(meta_inputs, jnp.float32)[:, None],
        meta_targets=jnp.asarray(meta_targets, jnp.float32),
        spans=jnp.stack(spans).astype(jnp.float32),
    )
