"""The hierarchical actor-critic of Algorithm 1, with DMPs as options.

The meta-controller sees the episode's canonical phase and picks the goal ``g_k`` of option ``k``
(a via-point, grasp, release or the destination); the sub-controller sees the option's own phase
and goal and outputs the forcing term ``f`` of eq. 1. Option ``k`` is a DMP from the position where
the previous option ended to ``g_k``, lasting ``ends[k] - ends[k-1]`` steps; it is sub-terminal
when its time is up (its phase has decayed to ``s_end``). Rewards:

* sub-controller, intrinsic: ``r_int = -(w_speed |xd|^2 dt + [option ends] w_goal |x - g_k|)
  + w_task r_ext`` (``w_task`` = ``task_weight``, 0 by default)
* meta-controller, extrinsic: the task's reward summed over the option (SMDP transition
  ``(s_0, g, R_ext, s')`` of Algorithm 1)

Both learners are instances of ``ddpg.DDPG``. A flat agent is the same machine with one option
whose goal is fixed to the demonstration's end, the task's extrinsic reward and no meta updates.
Everything here is written for one episode; ``vmap`` batches it.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array

from hdmpjax.dmp import transformation
from hdmpjax.dmp.transformation import DMPState, DMPSystem
from hdmpjax.rl.ddpg import DDPG, DDPGState, Transition, axis_factors
from hdmpjax.rl.hierarchy_config import HierarchyConfig, meta_actor_input, option_axis_table


@struct.dataclass
class AgentState:
    """Learner states of both controllers."""

    sub: DDPGState
    meta: DDPGState


class Episode(NamedTuple):
    sub: Transition  # leaves (T, ...)
    meta: Transition  # leaves (K, ...)
    positions: Array  # (T + 1, D) measured by the plant (the DMP's own output without one)
    references: Array  # (T + 1, D) the DMP's output
    goals: Array  # (K, D) goals chosen at the option starts
    extrinsic: Array  # (T,) extrinsic reward per step
    reward_terms: dict  # name -> () each term of the extrinsic reward summed over the episode
    final_info: dict  # the plant's metrics after the last step ({} without a plant)


class HierarchicalAgent(NamedTuple):
    """DMP options driven by a meta- and a sub-controller.

    ``reward_fn(t, x, xd, info) -> {name: term}`` is the task's extrinsic reward, term by term, of
    arriving at ``x`` with velocity ``xd`` at step ``t``; ``info`` is the plant's metrics dict
    (``{}`` without a plant). The reward is the sum of the terms.
    """

    sub: DDPG
    meta: DDPG
    system: DMPSystem
    config: HierarchyConfig
    dt: float
    scaled: Array  # (K, D) bool: option dimensions that take the (g - x0) forcing scale
    fixed_goal: Array  # (D,) goal of the flat agent
    option_goals: Any = None
    """(K, D) the demonstration's option goals (the dimensions past ``config.meta_dims``)."""
    spans: Any = None
    """(K, D) the demonstration's ``g - x0`` of each option (the "rotated" DMP formulation)."""
    plant: Any = None
    """Optional system that tracks the DMP's output: ``reset(key) -> state``,
    ``step(state, reference) -> (state, measured)`` and ``info(state) -> metrics`` (e.g. the UR3
    in MJX). Rewards are computed on what it measures; without one the DMP output is measured."""

    def meta_obs(self, t: Array, x: Array, xd: Array) -> tuple[Array, Array]:
        """(actor, critic) observations of the meta-controller at step ``t``."""
        s = jnp.exp(-self.system.alpha * t / self.config.num_steps)[None]
        return meta_actor_input(self.config, self.system.alpha, s), jnp.concatenate([s, x, xd])

    def schedule(self) -> tuple[np.ndarray, ...]:
        """Per step: (t, option index, step within the option, option length)."""
        return self.config.schedule()

    def start(self, x0: Array, key: Array) -> tuple:
        """The episode's carry at rest at ``x0`` (the plant reset with part of ``key``)."""
        key, key_plant = jax.random.split(key)
        plant_state = None if self.plant is None else self.plant.reset(key_plant)
        zeros = jnp.zeros_like(x0)
        goal_key = jax.random.fold_in(key, 1 << 20)  # one per episode: shared goal draws
        return (x0, zeros, x0, x0, zeros, key, goal_key, plant_state, x0)

    def step(self, state: AgentState, reward_fn, explore, carry: tuple, inputs) -> tuple:
        """One control step: meta goal (at option starts), forcing term, DMP, plant, rewards.

        ``explore`` (shape (K + 1,)) scales the goal noise of each option and the forcing noise.
        ``inputs`` is one row of ``schedule()``; returns ``(carry, outputs)`` for ``lax.scan``.
        """
        cfg = self.config
        x, xd, x_start, g, noise, key, goal_key, plant_state, measured = carry
        t, k, n, span = inputs
        dim = x.shape[0]
        key, key_goal, key_noise = jax.random.split(key, 3)
        meta_actor_obs, meta_obs = self.meta_obs(t, x, xd)
        if cfg.hierarchical:
            proposal = self.meta.act(state.meta, meta_actor_obs)
            factor = 1.0
            if cfg.option_noise:  # (dim,): option k's factor per goal dimension
                factor = jnp.asarray(option_axis_table(cfg.option_noise, dim))[k]
            if cfg.noise_groups and cfg.shared_group_draw:  # one draw for k's whole group
                key_goal = jax.random.fold_in(goal_key, jnp.asarray(cfg.noise_groups)[k])
            factor = factor * axis_factors(cfg.goal_axis_noise, dim)
            goal_noise = explore[k] * factor * cfg.meta_noise * jax.random.normal(key_goal, (dim,))
            proposal = proposal + goal_noise
            proposal = self.meta.bound(proposal)
            if cfg.meta_dims >= 0:
                kept = self.option_goals[k, cfg.meta_dims :]
                proposal = jnp.concatenate([proposal[: cfg.meta_dims], kept])
        else:
            proposal = self.fixed_goal
        starting = n == 0
        g = jnp.where(starting, proposal, g)
        x_start = jnp.where(starting, x, x_start)
        tau = span * self.dt
        s = jnp.exp(-self.system.alpha * n * self.dt / tau)
        actor_obs = jnp.concatenate([s[None], g])
        rho = cfg.noise_correlation
        noise = rho * noise + jnp.sqrt(1.0 - rho**2) * jax.random.normal(key_noise, (dim,))
        noise_scale = cfg.sub_noise * state.sub.actor["constants"]["out_std"] * explore[-1]
        f = self.sub.act(state.sub, actor_obs) + noise_scale * noise
        dmp = DMPState(x=x, v=tau * xd, s=s)
        reference = None if self.spans is None else self.spans[k]
        nxt = transformation.step(
            self.system, x_start, g, tau, self.scaled[k], dmp, f, self.dt, reference
        )
        x_next, xd_next = nxt.x, nxt.v / tau
        if self.plant is None:
            measured_next, measured_xd, info = x_next, xd_next, {}
        else:
            plant_state, measured_next = self.plant.step(plant_state, x_next)
            measured_xd = (measured_next - measured) / self.dt
            info = self.plant.info(plant_state)
        terms = reward_fn(t + 1, measured_next, measured_xd, info)
        r_ext = sum(terms.values())
        ending = n + 1 == span
        unit = jnp.where(jnp.arange(dim) < 3, 1.0 / cfg.length_unit, 1.0)
        r_int = -(cfg.speed_weight * jnp.sum((unit * xd_next) ** 2) * self.dt)
        r_int = r_int - ending * cfg.goal_weight * jnp.linalg.norm(unit * (x_next - g))
        r_int = r_int + cfg.task_weight * r_ext
        last = t + 1 == cfg.num_steps
        transition = Transition(
            actor_obs=actor_obs,
            obs=jnp.concatenate([actor_obs, x - g, xd]),
            action=f,
            reward=r_int if cfg.hierarchical else r_ext,
            discount=self.sub.config.gamma * (1.0 - (ending if cfg.hierarchical else last)),
            next_actor_obs=jnp.concatenate([nxt.s[None], g]),
            next_obs=jnp.concatenate([nxt.s[None], g, x_next - g, xd_next]),
        )
        out = (transition, meta_actor_obs, meta_obs, g, r_ext, terms, x_next, measured_next)
        carry = (x_next, xd_next, x_start, g, noise, key, goal_key, plant_state, measured_next)
        return carry, out

    def episode(
        self, state: AgentState, reward_fn, x0: Array, key: Array, explore: Array | float
    ) -> Episode:
        """One episode from rest at ``x0``; ``explore`` scales the exploration noise (0: greedy):
        a scalar for both levels, or ``(K + 1,)``: the goal noise of each option, then the
        forcing-term noise."""
        num_options = len(self.config.segment_ends)
        explore = jnp.broadcast_to(jnp.asarray(explore, jnp.float32), (num_options + 1,))
        inputs = tuple(jnp.asarray(a) for a in self.schedule())
        body = lambda carry, row: self.step(state, reward_fn, explore, carry, row)  # noqa: E731
        final, outs = jax.lax.scan(body, self.start(x0, key), inputs)
        return self.finish(x0, final, outs)

    def episodes(
        self, state: AgentState, reward_fn, x0: Array, keys: Array, explore: Array
    ) -> Episode:
        """``vmap(episode)`` over ``keys`` (B, 2) and ``explore`` (B, K + 1), written as one
        scan of the vmapped step: the same episodes, stacked on a leading axis. Vmapping a
        scan re-traces its body until the carry's batched leaves settle, with MJX inside it;
        this form traced pick-and-place's programs in a third less time (docs/BENCHMARKS.md,
        "tracing, and the host's work beside the device's")."""
        inputs = tuple(jnp.asarray(a) for a in self.schedule())
        carry = jax.vmap(lambda k: self.start(x0, k))(keys)
        step = jax.vmap(lambda c, e, row: self.step(state, reward_fn, e, c, row), (0, 0, None))
        final, outs = jax.lax.scan(lambda c, row: step(c, explore, row), carry, inputs)
        outs = jax.tree_util.tree_map(lambda a: jnp.swapaxes(a, 0, 1), outs)
        return jax.vmap(lambda f, o: self.finish(x0, f, o))(final, outs)

    def finish(self, x0: Array, final: tuple, outs: tuple) -> Episode:
        """The episode from the last carry and the stacked step outputs (SMDP meta transitions)."""
        cfg = self.config
        starts = np.array(cfg.segment_starts)
        _, seg, _, _ = self.schedule()
        gamma_meta = self.meta.config.gamma
        x_end, xd_end, *_, plant_end, _ = final
        sub, meta_actor_obs, meta_obs, goals, r_ext, terms, xs, measured = outs
        final_actor_obs, final_obs = self.meta_obs(jnp.asarray(cfg.num_steps), x_end, xd_end)
        next_index = np.append(starts[1:], 0)
        is_last = jnp.asarray(np.arange(len(starts)) == len(starts) - 1)
        pick = lambda a, a_final: jnp.where(  # noqa: E731
            is_last[:, None], a_final[None], a[next_index]
        )
        segment_return = jax.ops.segment_sum(r_ext, jnp.asarray(seg), num_segments=len(starts))
        discount = gamma_meta * (1.0 - is_last)
        if cfg.meta_monte_carlo:
            segment_return, discount = return_to_go(segment_return, gamma_meta), 0.0 * discount
        meta = Transition(
            actor_obs=meta_actor_obs[starts],
            obs=meta_obs[starts],
            action=goals[starts],
            reward=segment_return,
            discount=discount,
            next_actor_obs=pick(meta_actor_obs, final_actor_obs),
            next_obs=pick(meta_obs, final_obs),
        )
        return Episode(
            sub=sub,
            meta=meta,
            positions=jnp.concatenate([x0[None], measured], axis=0),
            references=jnp.concatenate([x0[None], xs], axis=0),
            goals=goals[starts],
            extrinsic=r_ext,
            reward_terms={name: jnp.sum(v) for name, v in terms.items()},
            final_info={} if self.plant is None else self.plant.info(plant_end),
        )


def return_to_go(rewards: Array, gamma: float) -> Array:
    """``G_k = r_k + gamma G_{k+1}`` over the last axis (``G_{K-1} = r_{K-1}``)."""

    def back(running, r):
        running = r + gamma * running
        return running, running

    _, returns = jax.lax.scan(back, jnp.zeros_like(rewards[..., -1]), jnp.moveaxis(rewards, -1, 0),
                              reverse=True)  # fmt: skip
    return jnp.moveaxis(returns, 0, -1)
