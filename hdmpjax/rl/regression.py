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
    ((variables, losses),) = fit_actors(
        [(key, actor, inputs, targets)], num_iters, learning_rate, eps, final_learning_rate,
        standardized,
    )  # fmt: skip
    return variables, losses


def fit_actors(
    problems: list[tuple[Array, Actor, Array, Array]],
    num_iters: int,
    learning_rate: float = 1e-4,
    eps: float = 1e-3,
    final_learning_rate: float | None = None,
    standardized: bool = False,
    unroll: int = 1,
) -> list[tuple[dict, Array]]:
    """``fit_actor`` of each ``(key, actor, inputs, targets)`` problem, all in one ``lax.scan``.

    The problems share nothing but the loop: each step takes one Adam step of every problem
    (Adam is per parameter; its step count, and so the schedule, is the same for all), so each
    result is what ``fit_actor`` gives that problem alone (equal to float rounding: XLA may
    fuse the two problems' reductions differently). Pre-training fits the sub- and meta-actor
    this way: one loop of 30k steps instead of two one after the other, for a GPU, where a step
    of such small networks may cost its kernel launches more than its arithmetic (timed by
    ``experiments/bench_pretrain.py``; on 2 CPU cores the wall time is the same either way).
    """
    setups = [_regression(key, actor, x, y, standardized) for key, actor, x, y in problems]
    rate = learning_rate
    if final_learning_rate is not None:
        alpha = final_learning_rate / learning_rate
        rate = optax.cosine_decay_schedule(learning_rate, max(num_iters, 1), alpha)
    opt = optax.adam(rate, eps=eps)

    def total(params):
        losses = jnp.stack([loss(p) for (_, loss), p in zip(setups, params, strict=True)])
        return jnp.sum(losses), losses  # d(sum)/d(params_i) = d(loss_i)/d(params_i)

    def body(carry, _):
        params, state = carry
        (_, losses), grads = jax.value_and_grad(total, has_aux=True)(params)
        updates, state = opt.update(grads, state, params)
        return (optax.apply_updates(params, updates), state), losses

    params = tuple(variables["params"] for variables, _ in setups)
    carry = (params, opt.init(params))
    (params, _), losses = jax.lax.scan(body, carry, length=num_iters, unroll=unroll)
    return [
        ({"params": p, "constants": variables["constants"]}, losses[:, i])
        for i, (p, (variables, _)) in enumerate(zip(params, setups, strict=True))
    ]


def _regression(key: Array, actor: Actor, inputs: Array, targets: Array, standardized: bool):
    """``(variables, loss(params))``: the actor's initial variables (its output scale from the
    targets, ``init_actor``) and the mean over samples of the summed squared output error,
    each output's error in units of its target's std when ``standardized``."""
    variables = init_actor(key, actor, inputs, targets)
    constants = variables["constants"]
    scale = 1.0
    if standardized:
        scale = jnp.reshape(constants["out_std"], (1,) * (targets.ndim - 1) + (-1,))

    def loss(params):
        pred = actor.apply({"params": params, "constants": constants}, inputs)
        return jnp.mean(jnp.sum(((pred - targets) / scale) ** 2, axis=-1))

    return variables, loss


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
