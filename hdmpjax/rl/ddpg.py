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

import dataclasses
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax
from flax import struct
from jax import Array

from hdmpjax.rl.networks import Actor, Critic


@dataclasses.dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters of one actor-critic learner (defaults: the paper author's DDPG settings)."""

    gamma: float = 0.99
    """Discount per transition."""
    actor_lr: float = 1e-4
    """Adam learning rate of the actor."""
    actor_decay_steps: int = 0
    """> 0: the actor's rate follows a cosine from ``actor_lr`` to a tenth of it over this many
    actor updates, then stays there (0: constant). Meant for goals that eq. 7 prices by their
    distance (kinked at the point: the policy gradient has the same size on either side, so at a
    constant rate a goal can step across it); on pick-and-place it was within the runs' spread
    (docs/BENCHMARKS.md), so it is off by default."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic."""
    critic_weight_decay: float = 0.0
    """Decoupled weight decay of the critic (the author's L2 was 1e-2)."""
    soft_update: float = 0.01
    """Polyak coefficient rho of the target networks."""
    batch_size: int = 256
    """Transitions per gradient step."""
    max_grad_norm: float = 10.0
    """Global-norm clip of both gradients."""
    twin_critics: bool = True
    """Clipped double-Q (TD3, Fujimoto et al. 2018): bootstrap from the smaller of two critics."""
    target_noise: float = 0.2
    """TD3 target-policy smoothing: std of the noise on pi'(o'), relative to the actor's out_std."""
    target_noise_clip: float = 0.5
    """Clip of that noise, relative to out_std."""
    noise_unit: float = 0.0
    """> 0: the target noise and its clip are in these action units instead of the actor's
    out_std. The meta-actor's out_std is the spread of the goals over all options (0.07-0.22 m
    in pick-and-place), so relative to it the smoothing is 2-4x the centimetre goal exploration
    and the bootstrap blurs goals over ~4-10 cm (its clip)."""
    prior_weight: float = 0.0
    """Weight of a proximal term ``mean |(pi - pi_0) / out_std|^2`` that keeps the actor near its
    pre-trained policy ``pi_0`` (0: plain DPG). The critic's gradient per step is noisy; without
    the term the forcing-term actor drifted off the demonstration within a few hundred updates."""
    prior_axes: tuple[float, ...] = ()
    """Factors of the proximal term per leading action dimension (empty: 1 for every one; the
    dimensions past the tuple keep 1): ``sum_d c_d ((pi - pi_0) / out_std)_d^2``. A goal's
    height can be held harder than its horizontal position (pick-and-place's meta: ``(1, 1,
    100)``; docs/BENCHMARKS.md, "the via-points free in x-y, held in height")."""
    trust_weight: float = 0.0
    """Weight of a trust-region term ``mean |(pi - pi') / out_std|^2`` to the target actor
    ``pi'`` (the Polyak average of the last ~``1 / soft_update`` actors; 0: off). Where
    ``prior_weight`` holds the actor near the pre-trained policy, this holds each step near the
    recent actors, whose neighbourhood the exploring episodes in the buffer cover: a goal may
    travel far over many iterations but not leave its critic's data in one (cf. the proximal
    steps of TRPO / PPO, Schulman et al. 2015, 2017, for a deterministic actor)."""
    normalize_q: bool = False
    """Divide the actor's Q term by the batch's mean |Q| (no gradient through it), as TD3+BC does
    (Fujimoto & Gu 2021, eq. 3: lambda = alpha / mean|Q|): the pull of the critic then no longer
    grows with the return's scale, which jumps by 10^3 when an episode drops the object, and
    ``prior_weight`` keeps one meaning across tasks."""
    residual_critic: bool = False
    """The critic sees the action as its deviation from the pre-trained actor's,
    ``Q(o, a - pi_0(a_o))`` (standardised like its other inputs, so by the exploration noise):
    the same function class, re-parametrised. With absolute actions the meta-critic's goal
    input is standardised by the spread of the goals over all options (tens of cm), so the
    centimetre-scale exploration around each option's goal is a few hundredths of a unit, and
    its action gradient came out 10x smaller than the true one and in the wrong direction. With
    this and ``noise_unit`` (without it the bootstrap leaves the data and diverges) the error fell
    to 1.6-3.2 return per metre, but the goals then held only under a 20x stronger meta prior
    (``experiments/studies/pickplace_critic_check.py``; docs/BENCHMARKS.md). Off by default."""

    critic_head: str = "mlp"
    """``mlp``: ``Q`` an MLP of ``(o, a)`` (``networks.Critic``); ``quadratic``: ``Q`` quadratic
    in the action with the coefficients an MLP of ``o`` (``networks.QuadraticCritic``, Gu et al.
    2016's normalized advantage function), a local model whose action gradient holds beyond the
    exploring actions it was fitted on."""

    network_dtype: str = "float32"
    """The dtype the actor's and critics' layers compute in: ``float32`` or ``bfloat16``
    (parameters, optimiser state and outputs stay float32; a throughput lever:
    docs/BENCHMARKS.md)."""

    ensemble: int = 0
    """> 0: this many critics, independently initialised and trained on the same batches; the
    actor ascends their mean (an ensemble's mean Q has a lower-variance action gradient than one
    critic's; cf. Chen et al. 2021, REDQ), the bootstrap takes the smaller of the first two
    (``twin_critics``) or the first. 0: the twin pair (or one critic), the first ascended."""

    @property
    def num_critics(self) -> int:
        if self.ensemble > 0:
            return self.ensemble
        return 2 if self.twin_critics else 1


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
