"""Supervised regression of an actor onto targets (the pre-training of paper sec. III-A).

``L = sum_s (f_target(s) - f(s))^2`` minimised with Adam; the paper's settings are learning rate
1e-4, stability constant (epsilon) 1e-3 and TensorFlow's default betas.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax
from jax import Array

from hdmpjax.rl.networks import Actor, init_actor


def fit_actor(
    key: Array,
    actor: Actor,
    inputs: Array,
    targets: Array,
    num_iters: int,
    learning_rate: float = 1e-4,
    eps: float = 1e-3,
) -> tuple[dict, Array]:
    """Full-batch Adam regression of ``actor(inputs)`` onto ``targets``; returns vars and losses."""
    variables = init_actor(key, actor, inputs, targets)
    constants = variables["constants"]
    opt = optax.adam(learning_rate, eps=eps)

    def loss_fn(params):
        pred = actor.apply({"params": params, "constants": constants}, inputs)
        return jnp.mean(jnp.sum((pred - targets) ** 2, axis=-1))

    def body(carry, _):
        params, state = carry
        loss, grads = jax.value_and_grad(loss_fn)(params)
        updates, state = opt.update(grads, state, params)
        return (optax.apply_updates(params, updates), state), loss

    init = (variables["params"], opt.init(variables["params"]))
    (params, _), losses = jax.lax.scan(body, init, length=num_iters)
    return {"params": params, "constants": constants}, losses
