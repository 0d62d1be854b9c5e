"""The options of ``HierarchicalAgent`` with RBF forcing terms: the black-box search space.

The parameters ``theta`` (one flat vector) are what the HRL's two controllers act on:

* the goal positions ``g_k[:3]`` (x, y, z) of the K options (the meta-controller's action),
  initialised at the demonstration's option end points (``pretrain.option_targets``); the
  orientation and gripper goals stay the demo's;
* per option k and position dim d the N weights of the forcing term (the sub-controller's
  action), ``f_kd(s) = s sum_i psi_i(s) w_kdi / sum_i psi_i(s)`` (``dmp.forcing``, Ijspeert et
  al. 2013), least-squares fitted to the option's eq. 4 targets ``f_target`` (the sub-actor's
  pre-training targets). The orientation and gripper dims' weights are fitted the same way and
  kept fixed.

Layout: ``theta = [g_1..K (K x 3), w (K x 3 x N)]``. Exploration scales ``scale`` of the same
shape: ``goal_std`` [m] for goals (one value, or one per option); for option k's weights
``weight_std * RMS_k(f_target[:, :3])`` (one value per option: a position dim that does not
move in an option still explores).

``episode`` integrates the 7-D DMP option by option exactly as ``HierarchicalAgent.step`` does
(option k from where option k-1 ended to ``g_k``, ``tau`` = option length x dt, phase
``s = exp(-alpha n dt / tau)``, ``transformation.step``), with ``f`` from the weights instead of
the sub-actor, optionally tracked by a plant, with the task's reward per step on what is measured.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from hdmpjax.dmp import forcing, transformation
from hdmpjax.dmp.transformation import DMPState, DMPSystem
from hdmpjax.rl.hierarchical import Episode
from hdmpjax.rl.hierarchy_config import HierarchyConfig
from hdmpjax.rl.pretrain import option_targets

POSITION_DIMS = 3


class RBFOptions(NamedTuple):
    """The fitted options and the layout of ``theta``."""

    system: DMPSystem
    config: HierarchyConfig
    dt: float
    basis: forcing.RBFBasis
    scaled: Array  # (K, D) bool, as the agent's
    spans: Array  # (K, D) the demo's g - x0 per option, as the agent's
    goals: Array  # (K, D) the demo's option goals
    weights: Array  # (K, D, N) fitted weights of every dim
    theta0: Array  # (P,) the demo's fit
    scale: Array  # (P,) exploration std per parameter (sigma = 1)

    def unpack(self, theta: Array) -> tuple[Array, Array]:
        """(K, D) goals and (K, D, N) weights of ``theta``."""
        k, _, n = self.weights.shape
        cut = k * POSITION_DIMS
        goals = self.goals.at[:, :POSITION_DIMS].set(theta[:cut].reshape(k, POSITION_DIMS))
        w = theta[cut:].reshape(k, POSITION_DIMS, n)
        return goals, self.weights.at[:, :POSITION_DIMS].set(w)


def fit_options(
    system: DMPSystem,
    demo: np.ndarray,
    dt: float,
    segment_ends: tuple[int, ...],
    min_amplitude: float,
    num_basis: int,
    goal_std: float | tuple[float, ...],
    weight_std: float,
    ridge: float = 1e-8,
) -> RBFOptions:
    """Fits every option's forcing term to its eq. 4 targets (ridge-regularised least squares
    ``w = (Phi^T Phi + ridge tr(Phi^T Phi)/N I)^-1 Phi^T f_target``, in float64)."""
    targets = option_targets(system, demo, dt, segment_ends, min_amplitude)
    basis = forcing.make_basis(num_basis, system.alpha)
    inputs = np.asarray(targets.sub_inputs, np.float64)
    values = np.asarray(targets.sub_targets, np.float64)
    weights, rms, start = [], [], 0
    for end in segment_ends:
        phase, f = inputs[start:end, 0], values[start:end]
        phi = np.asarray(jax.vmap(lambda s: forcing.features(basis, s))(jnp.asarray(phase)))
        phi = phi.astype(np.float64)
        gram = phi.T @ phi
        gram += ridge * np.trace(gram) / num_basis * np.eye(num_basis)
        weights.append(np.linalg.solve(gram, phi.T @ f).T)  # (D, N)
        rms.append(np.sqrt(np.mean(f[:, :POSITION_DIMS] ** 2)))
        start = end
    weights = np.stack(weights)
    k = len(segment_ends)
    goals = np.asarray(targets.meta_targets)
    theta0 = np.concatenate([goals[:, :POSITION_DIMS].ravel(), weights[:, :POSITION_DIMS].ravel()])
    weight_scale = np.repeat(weight_std * np.asarray(rms), POSITION_DIMS * num_basis)
    goal_std = np.broadcast_to(np.asarray(goal_std, np.float64), (k,))
    scale = np.concatenate([np.repeat(goal_std, POSITION_DIMS), weight_scale])
    config = HierarchyConfig(segment_ends=tuple(segment_ends))
    return RBFOptions(
        system=system,
        config=config,
        dt=dt,
        basis=basis,
        scaled=targets.scaled,
        spans=targets.spans,
        goals=jnp.asarray(goals, jnp.float32),
        weights=jnp.asarray(weights, jnp.float32),
        theta0=jnp.asarray(theta0, jnp.float32),
        scale=jnp.asarray(scale, jnp.float32),
    )


def episode(opts: RBFOptions, theta: Array, x0: Array, key: Array, reward_fn, plant=None):
    """One episode of the options ``theta`` from rest at ``x0`` (``hierarchical.Episode`` with
    ``sub`` / ``meta`` None). ``reward_fn(t, x, xd, info)`` and ``plant`` (reset with the second
    half of ``key``, as ``HierarchicalAgent.start`` does) are the agent's."""
    goals, weights = opts.unpack(theta)
    _, key_plant = jax.random.split(key)
    plant_state = None if plant is None else plant.reset(key_plant)
    zeros = jnp.zeros_like(x0)

    def body(carry, row):
        x, xd, x_start, g, plant_state, measured = carry
        t, k, n, span = row
        starting = n == 0
        g = jnp.where(starting, goals[k], g)
        x_start = jnp.where(starting, x, x_start)
        tau = span * opts.dt
        s = jnp.exp(-opts.system.alpha * n * opts.dt / tau)
        f = forcing.rbf_forcing(opts.basis, weights[k], s)
        dmp = DMPState(x=x, v=tau * xd, s=s)
        nxt = transformation.step(
            opts.system, x_start, g, tau, opts.scaled[k], dmp, f, opts.dt, opts.spans[k]
        )
        x_next, xd_next = nxt.x, nxt.v / tau
        if plant is None:
            measured_next, measured_xd, info = x_next, xd_next, {}
        else:
            plant_state, measured_next = plant.step(plant_state, x_next)
            measured_xd = (measured_next - measured) / opts.dt
            info = plant.info(plant_state)
        terms = reward_fn(t + 1, measured_next, measured_xd, info)
        carry = (x_next, xd_next, x_start, g, plant_state, measured_next)
        return carry, (sum(terms.values()), terms, x_next, measured_next)

    rows = tuple(jnp.asarray(a) for a in opts.config.schedule())
    final, (r_ext, terms, xs, measured) = jax.lax.scan(
        body, (x0, zeros, x0, x0, plant_state, x0), rows
    )
    return Episode(
        sub=None,
        meta=None,
        positions=jnp.concatenate([x0[None], measured], axis=0),
        references=jnp.concatenate([x0[None], xs], axis=0),
        goals=goals,
        extrinsic=r_ext,
        reward_terms={name: jnp.sum(v) for name, v in terms.items()},
        final_info={} if plant is None else plant.info(final[4]),
    )
