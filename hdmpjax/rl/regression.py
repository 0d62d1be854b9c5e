"""Supervised regression of an actor onto targets (the pre-training of paper sec. III-A).

``L = sum_s (f_target(s) - f(s))^2`` minimised with Adam; the paper's settings are learning rate
1e-4, stability constant (epsilon) 1e-3 and TensorFlow's default betas. ``fit_mlp`` fits the
actor MLP as a DMP's forcing term of the phase.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax
from flax import struct
from jax import Array

from hdmpjax.dmp.fit import DMPTask, forcing_target, phases, task_from_positions
from hdmpjax.dmp.transformation import DMPSystem
from hdmpjax.rl.networks import Actor, init_actor


def fit_actor(
    key: Array,
    actor: Actor,
    inputs: Array,
    targets: Array,
    num_iters: int,
    learning_rate: float = 1e-4,
    eps: float = 1e-3,
    final_learning_rate: float | None = None,
    standardized: bool = False,
) -> tuple[dict, Array]:
    """Full-batch Adam regression of ``actor(inputs)`` onto ``targets``; returns vars and losses.

    The step size is ``learning_rate`` throughout (the paper's), or with ``final_learning_rate``
    a cosine decay from ``learning_rate`` to it over the ``num_iters`` steps
    (``optax.cosine_decay_schedule``), which lets a larger first step size settle. With
    ``standardized`` each output dimension's error is divided by that dimension's target std
    (the network's own output scale), so that a dimension with large targets (a gripper's
    open/close forcing) does not take the fit from the others.
    """
    variables = init_actor(key, actor, inputs, targets)
    constants = variables["constants"]
    rate = learning_rate
    if final_learning_rate is not None:
        alpha = final_learning_rate / learning_rate
        rate = optax.cosine_decay_schedule(learning_rate, max(num_iters, 1), alpha)
    opt = optax.adam(rate, eps=eps)
    scale = 1.0
    if standardized:
        scale = jnp.reshape(constants["out_std"], (1,) * (targets.ndim - 1) + (-1,))

    def loss_fn(params):
        pred = actor.apply({"params": params, "constants": constants}, inputs)
        return jnp.mean(jnp.sum(((pred - targets) / scale) ** 2, axis=-1))

    def body(carry, _):
        params, state = carry
        loss, grads = jax.value_and_grad(loss_fn)(params)
        updates, state = opt.update(grads, state, params)
        return (optax.apply_updates(params, updates), state), loss

    init = (variables["params"], opt.init(variables["params"]))
    (params, _), losses = jax.lax.scan(body, init, length=num_iters)
    return {"params": params, "constants": constants}, losses


@struct.dataclass
class MLPDMP:
    """A DMP whose forcing term is the actor MLP of the phase (paper sec. III-A)."""

    task: DMPTask
    variables: dict

    def forcing(self, s: Array) -> Array:
        return Actor(action_dim=self.task.x0.shape[0]).apply(self.variables, s[None])


def fit_mlp(
    key: Array,
    system: DMPSystem,
    positions: Array,
    dt: float,
    num_iters: int = 20_000,
    learning_rate: float = 1e-4,
    eps: float = 1e-3,
) -> tuple[MLPDMP, Array]:
    """Fits the 3 x 32 ReLU actor MLP to ``f_target`` with Adam (paper: lr 1e-4, eps 1e-3).

    The network output is an unbounded affine map of the last layer (mean + std of the
    targets), never clipped to the demonstration's range. Returns the DMP and the loss curve.
    """
    task = task_from_positions(positions, dt)
    target = forcing_target(system, task, positions, dt)
    s = phases(system, task, target.shape[0], dt)[:, None]
    actor = Actor(action_dim=target.shape[1])
    variables, losses = fit_actor(key, actor, s, target, num_iters, learning_rate, eps)
    return MLPDMP(task=task, variables=variables), losses
