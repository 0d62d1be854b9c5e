"""Deep deterministic policy gradient (Lillicrap et al. 2016; Silver et al. 2014), the paper's [6].

Critic regression onto the target-network bootstrap

    y = r + d * Q'(o', pi'(a_o')),    L_Q = mean (Q(o, a) - y)^2

where ``d`` is the stored discount (``gamma`` or 0 at a terminal), and the actor ascends
``mean Q(o, pi(a_o))``. The actor may see fewer inputs (``actor_obs``) than the critic (``obs``):
the paper's actors see only the phase and goal. Targets follow by Polyak averaging,
``theta' <- (1 - rho) theta' + rho theta``. Two TD3 safeguards are on by default (and can be
switched off for plain DDPG): the bootstrap takes the smaller of two critics, and the target
action carries clipped noise. Without them the meta-controller's critic over-estimated and the
actor drifted away from the via-points (see docs/BENCHMARKS.md). The meta- and
sub-controllers are two instances of this one learner (``hierarchical.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax
from flax import struct
from jax import Array

from hdmpjax.rl.ddpg_config import DDPGConfig
from hdmpjax.rl.networks import Actor, Critic

__all__ = ["DDPG", "DDPGConfig", "DDPGState", "Transition", "axis_factors"]


class Transition(NamedTuple):
    """One step for a learner; ``discount`` is gamma, or 0 where the episode or option ended."""

    actor_obs: Array
    obs: Array
    action: Array
    reward: Array
    discount: Array
    next_actor_obs: Array
    next_obs: Array


@struct.dataclass
class DDPGState:
    actor: dict
    prior_actor: dict
    critic: dict
    target_actor: dict
    target_critic: dict
    actor_opt: optax.OptState
    critic_opt: optax.OptState


class DDPG(NamedTuple):
    """A learner as pure functions (optax style)."""

    actor: Actor
    critic: Critic
    config: DDPGConfig
    low: Array | None = None
    """Optional lower bound of the actions (e.g. the workspace of a goal); None: unbounded."""
    high: Array | None = None
    """Optional upper bound of the actions."""
    prior_scale: Callable[[Array], Array] | None = None
    """Optional per-sample factor of ``prior_weight`` from the actor's observations,
    ``(batch, obs) -> (batch,)``, or per action dimension ``(batch, action)`` (None: 1); the meta
    learner's per-option (and per-axis) proximal weights."""

    def bound(self, action: Array) -> Array:
        """``action`` clipped to ``[low, high]`` (unchanged when the learner is unbounded)."""
        if self.low is None:
            return action
        lead = (1,) * (action.ndim - 1)
        return jnp.clip(action, self.low.reshape(*lead, -1), self.high.reshape(*lead, -1))

    def _optimisers(self):
        cfg = self.config
        actor_lr = cfg.actor_lr
        if cfg.actor_decay_steps > 0:  # counts the actor's own steps (none while it is held)
            actor_lr = optax.cosine_decay_schedule(cfg.actor_lr, cfg.actor_decay_steps, 0.1)
        actor_opt = optax.chain(optax.clip_by_global_norm(cfg.max_grad_norm), optax.adam(actor_lr))
        critic_opt = optax.chain(
            optax.clip_by_global_norm(cfg.max_grad_norm),
            optax.adamw(cfg.critic_lr, weight_decay=cfg.critic_weight_decay),
        )
        return actor_opt, critic_opt

    def init(self, actor_vars: dict, critic_vars: dict) -> DDPGState:
        """State from (pre-trained) actor variables and initial critic variables."""
        actor_opt, critic_opt = self._optimisers()
        return DDPGState(
            actor=actor_vars,
            prior_actor=actor_vars,
            critic=critic_vars,
            target_actor=actor_vars,
            target_critic=critic_vars,
            actor_opt=actor_opt.init(actor_vars["params"]),
            critic_opt=critic_opt.init(critic_vars["params"]),
        )

    def act(self, state: DDPGState, actor_obs: Array) -> Array:
        """Deterministic action ``pi(actor_obs)``, clipped to the bounds if there are any."""
        return self.bound(self.actor.apply(state.actor, actor_obs))

    def critic_action(self, state: DDPGState, actor_obs: Array, action: Array) -> Array:
        """What the critic sees of ``action``: itself, or with ``residual_critic`` its deviation
        from the pre-trained actor's output at ``actor_obs``."""
        if not self.config.residual_critic:
            return action
        return action - self.bound(self.actor.apply(state.prior_actor, actor_obs))

    def q_values(self, variables: dict, obs: Array, action: Array) -> Array:
        """All critics' values, shape (num_critics, ...): ``variables`` are stacked on axis 0."""
        return jax.vmap(lambda v: self.critic.apply(v, obs, action))(variables)

    def q_value(self, variables: dict, obs: Array, action: Array) -> Array:
        """The first critic's value (the one the actor ascends)."""
        return self.q_values(variables, obs, action)[0]

    def update(
        self, state: DDPGState, batch: Transition, key: Array, update_actor: Array | bool = True
    ) -> tuple[DDPGState, dict]:
        """One critic step, one actor step (skipped unless ``update_actor``), soft targets."""
        cfg = self.config
        actor_opt, critic_opt = self._optimisers()
        next_action = self.actor.apply(state.target_actor, batch.next_actor_obs)
        unit = state.actor["constants"]["out_std"] if cfg.noise_unit <= 0 else cfg.noise_unit
        noise_std = jnp.broadcast_to(unit, next_action.shape)
        smooth = cfg.target_noise * jax.random.normal(key, next_action.shape)
        smooth = jnp.clip(smooth, -cfg.target_noise_clip, cfg.target_noise_clip) * noise_std
        next_action = self.bound(next_action + smooth)
        next_action = self.critic_action(state, batch.next_actor_obs, next_action)
        next_qs = self.q_values(state.target_critic, batch.next_obs, next_action)
        next_q = jnp.min(next_qs[: 2 if cfg.twin_critics else 1], axis=0)
        target = jax.lax.stop_gradient(batch.reward + batch.discount * next_q)

        action = self.critic_action(state, batch.actor_obs, batch.action)

        def critic_loss(params):
            qs = self.q_values({**state.critic, "params": params}, batch.obs, action)
            return jnp.mean(jnp.sum((qs - target[None]) ** 2, axis=0)), qs[0]

        (c_loss, q), c_grads = jax.value_and_grad(critic_loss, has_aux=True)(state.critic["params"])
        c_updates, c_opt = critic_opt.update(c_grads, state.critic_opt, state.critic["params"])
        critic = {**state.critic, "params": optax.apply_updates(state.critic["params"], c_updates)}

        prior = self.actor.apply(state.prior_actor, batch.actor_obs)
        if cfg.trust_weight > 0:
            recent = self.actor.apply(state.target_actor, batch.actor_obs)
        lead = (1,) * (prior.ndim - 1)
        out_std = state.actor["constants"]["out_std"].reshape(*lead, -1)
        axes = axis_factors(cfg.prior_axes, prior.shape[-1]).reshape(*lead, -1)

        def actor_loss(params):
            raw = self.actor.apply({**state.actor, "params": params}, batch.actor_obs)
            action = self.critic_action(state, batch.actor_obs, self.bound(raw))
            if cfg.ensemble > 0:
                q_batch = jnp.mean(self.q_values(critic, batch.obs, action), axis=0)
            else:
                q_batch = self.q_value(critic, batch.obs, action)
            q = jnp.mean(q_batch)
            if cfg.normalize_q:
                q = q / jax.lax.stop_gradient(jnp.mean(jnp.abs(q_batch)) + 1e-6)
            squares = axes * ((raw - prior) / out_std) ** 2
            per_sample = jnp.sum(squares, axis=-1)
            if self.prior_scale is not None:  # a factor per sample, or per sample and dimension
                scale = self.prior_scale(batch.actor_obs)
                if scale.ndim == squares.ndim:
                    per_sample = jnp.sum(squares * scale, axis=-1)
                else:
                    per_sample = per_sample * scale
            loss = -q + cfg.prior_weight * jnp.mean(per_sample)
            if cfg.trust_weight > 0:
                step = jnp.sum(((raw - recent) / out_std) ** 2, axis=-1)
                loss = loss + cfg.trust_weight * jnp.mean(step)
            return loss

        a_loss, a_grads = jax.value_and_grad(actor_loss)(state.actor["params"])
        a_updates, a_opt = actor_opt.update(a_grads, state.actor_opt, state.actor["params"])
        new_actor_params = optax.apply_updates(state.actor["params"], a_updates)
        keep = jnp.asarray(update_actor)
        actor_params = jax.tree_util.tree_map(
            lambda new, old: jnp.where(keep, new, old), new_actor_params, state.actor["params"]
        )
        a_opt = jax.tree_util.tree_map(
            lambda new, old: jnp.where(keep, new, old), a_opt, state.actor_opt
        )
        actor = {**state.actor, "params": actor_params}
        rho = self.config.soft_update
        new_state = DDPGState(
            actor=actor,
            prior_actor=state.prior_actor,
            critic=critic,
            target_actor=optax.incremental_update(actor, state.target_actor, rho),
            target_critic=optax.incremental_update(critic, state.target_critic, rho),
            actor_opt=a_opt,
            critic_opt=c_opt,
        )
        metrics = {"critic_loss": c_loss, "actor_loss": a_loss, "q_mean": jnp.mean(q)}
        return new_state, metrics


def axis_factors(factors: tuple[float, ...], dim: int) -> Array:
    """(dim,) the per-dimension ``factors`` padded with ones; more factors than dimensions is a
    configuration error."""
    if len(factors) > dim:
        raise ValueError(f"{len(factors)} per-axis factors for actions of {dim} dimensions")
    return jnp.asarray(tuple(factors) + (1.0,) * (dim - len(factors)), jnp.float32)
