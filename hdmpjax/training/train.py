"""One compiled training chunk for the hierarchical (or flat) agent: rollouts, buffers, updates.

``make_trainer`` returns pure functions. ``chunk`` is a ``lax.scan`` over iterations; each
iteration runs ``num_envs`` episodes in parallel (``vmap`` of ``HierarchicalAgent.episode``),
writes their transitions into the device replay buffers, then takes ``sub_updates`` and
``meta_updates`` DDPG steps (Algorithm 1 updates once per environment step; batching the same
number of updates after a batch of episodes is the usual vectorised form). A deterministic
(greedy) episode runs as one more lane of each iteration's batch, so the greedy metrics of
iteration i are those of the policy that iteration i starts from (the last update's result is
measured by the evaluation after training). ``vmap`` over seeds happens outside.

Faults: every episode starts from the plant's reset, so a state that turns non-finite (a
physics blow-up) ends with its episode; that episode's transitions are not written to either
buffer, its metrics are left out of the ``explore_*`` means, and ``nonfinite_episodes`` counts
it.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array

from hdmpjax.rl import replay
from hdmpjax.rl.hierarchical import AgentState, Episode, HierarchicalAgent
from hdmpjax.rl.networks import init_critic
from hdmpjax.training import devices
from hdmpjax.training.train_config import TrainConfig


@struct.dataclass
class KeptPolicy:
    """The actors with the best greedy return seen in training (one seed): a conservative
    choice whose floor is the pre-trained policy, since the first iteration's greedy episode
    runs the pre-trained actors. Iteration i's greedy episode checks the actors after i rounds
    of updates; ``iteration`` is that i for the kept ones (the last iterate, which no iteration
    checks, is a candidate by ``training.pickplace_eval.check_last``)."""

    sub_actor: dict
    meta_actor: dict
    eval_return: Array
    iteration: Array


@struct.dataclass
class TrainState:
    agent: AgentState
    sub_buffer: replay.BufferState
    meta_buffer: replay.BufferState
    key: Array
    iteration: Array
    kept: KeptPolicy


def with_actors(ts: TrainState, sub_actor: dict, meta_actor: dict) -> TrainState:
    """``ts`` with both controllers' actors replaced (batched states work)."""
    agent = ts.agent
    return ts.replace(
        agent=agent.replace(
            sub=agent.sub.replace(actor=sub_actor), meta=agent.meta.replace(actor=meta_actor)
        )
    )


def kept_states(ts: TrainState) -> TrainState:
    """``ts`` with both actors set to the kept ones (``KeptPolicy``)."""
    return with_actors(ts, ts.kept.sub_actor, ts.kept.meta_actor)


def keep_better(kept: KeptPolicy, agent: AgentState, eval_return: Array, iteration) -> KeptPolicy:
    """``kept``, or ``agent``'s actors if their greedy return is higher (a NaN never is)."""
    better = eval_return > kept.eval_return
    candidate = KeptPolicy(agent.sub.actor, agent.meta.actor, eval_return, iteration)
    return jax.tree_util.tree_map(lambda new, old: jnp.where(better, new, old), candidate, kept)


class Trainer(NamedTuple):
    init: callable
    chunk: callable


def make_trainer(
    agent: HierarchicalAgent, reward_fn, metrics_fn, x0: Array, cfg: TrainConfig, mesh=None
):
    """Pure ``init(key, sub_actor, meta_actor) -> (TrainState, pre-trained greedy Episode)`` and
    ``chunk(ts) -> (ts, metrics)``; with a ``mesh`` (``devices.episode_mesh``) the episodes of
    an iteration are spread over its devices.

    ``reward_fn(t, x, xd, info) -> {term: value}`` (see ``HierarchicalAgent``);
    ``metrics_fn(episode) -> {name: scalar}`` is logged for the greedy episode and, as
    ``explore_<name>``, averaged over the exploring batch; each reward term is logged as
    ``r_<term>``.
    """

    def exploration(explore: Array | float) -> tuple[Array, Array]:
        """Noise scales (num_envs, K + 1) of the exploring episodes (``HierarchicalAgent.episode``)
        and which of their K meta transitions feed the meta buffer, (num_envs, K) bool: all, or
        with ``split_exploration`` those of the first ``meta_share`` of the episodes, each of
        which moves the goals of one option j, or of one of ``noise_groups`` (j its first option),
        taking them in turn (``option_turns`` times each), and no forcing term; of such an
        episode, with Monte-Carlo option returns and ``greedy_tail``, only the options k >= j
        (see ``HierarchyConfig.greedy_tail``)."""
        hcfg = agent.config
        num_options = len(hcfg.segment_ends)
        scales = jnp.full((cfg.num_envs, num_options + 1), explore, jnp.float32)
        if not (hcfg.split_exploration and hcfg.hierarchical):
            return scales, jnp.ones((cfg.num_envs, num_options), bool)
        group = np.asarray(hcfg.noise_groups or range(num_options))
        groups = np.unique(group)
        first = np.asarray([np.flatnonzero(group == g)[0] for g in groups])
        turns = np.asarray(hcfg.option_turns or np.ones(len(groups), int))
        cycle = jnp.asarray(np.repeat(np.arange(len(groups)), turns))  # a group per slot
        episode = jnp.arange(cfg.num_envs)
        meta = episode < int(hcfg.meta_share * cfg.num_envs)  # floor: half is num_envs // 2
        option = jnp.arange(num_options)[None]
        moved = cycle[episode % len(cycle)][:, None]  # which group the episode explores
        moves = jnp.asarray(group)[None] == jnp.asarray(groups)[moved]
        goal_scales = jnp.where(meta[:, None] & moves, scales[:, :-1], 0.0)
        forcing_scale = jnp.where(meta, 0.0, scales[:, -1])
        feeds = jnp.broadcast_to(meta[:, None], (cfg.num_envs, num_options))
        if hcfg.meta_monte_carlo and hcfg.greedy_tail:
            feeds = feeds & (option >= jnp.asarray(first)[moved])
        return jnp.concatenate([goal_scales, forcing_scale[:, None]], axis=1), feeds

    run_lanes = devices.lanes(lambda s, k, e: agent.episodes(s, reward_fn, x0, k, e), mesh)

    def rollouts(state: AgentState, key: Array, explore: Array | float, key_greedy: Array):
        """``num_envs`` exploring episodes and one greedy one (noise scale 0), all in one vmapped
        scan: the greedy episode adds a lane to the batch, not a second sequential pass; with a
        ``mesh`` each device runs its share of the lanes (``devices.lanes``). Also returns the
        exploring episodes' meta-buffer mask, (num_envs, K) (``exploration``)."""
        scales, meta_mask = exploration(explore)
        batch = (jax.random.split(key, cfg.num_envs), scales)
        episodes, greedy = run_lanes(state, batch, (key_greedy, jnp.zeros_like(scales[0])))
        return episodes, greedy, meta_mask

    def flat(tree):
        return jax.tree_util.tree_map(lambda x: x.reshape(-1, *x.shape[2:]), tree)

    def finite_episodes(episodes) -> Array:
        """(num_envs,) bool: the episode's transitions and measured path are all finite."""
        leaves = jax.tree_util.tree_leaves((episodes.sub, episodes.meta, episodes.positions))
        per_leaf = [jnp.all(jnp.isfinite(x.reshape(x.shape[0], -1)), axis=1) for x in leaves]
        return jnp.all(jnp.stack(per_leaf), axis=0)

    def per_step(finite: Array, transitions) -> Array:
        """The episode mask repeated over the episode's transitions, as ``flat`` lays them."""
        steps = jax.tree_util.tree_leaves(transitions)[0].shape[1]
        return jnp.repeat(finite, steps)

    def init(key: Array, sub_actor: dict, meta_actor: dict) -> tuple[TrainState, Episode]:
        """The training state (critics standardised by a probe batch of exploring episodes,
        empty buffers) and the pre-trained actors' greedy episode, run in the same batch."""
        key, key_sub, key_meta, key_roll, key_greedy = jax.random.split(key, 5)
        empty = {"params": {}}
        probe = AgentState(
            sub=agent.sub.init(sub_actor, empty), meta=agent.meta.init(meta_actor, empty)
        )
        episodes, pretrained, _ = rollouts(probe, key_roll, 1.0, key_greedy)
        sub_tr, meta_tr = flat(episodes.sub), flat(episodes.meta)
        sub_critic = init_critics(key_sub, agent.sub, probe.sub, sub_tr)
        meta_critic = init_critics(key_meta, agent.meta, probe.meta, meta_tr)
        state = AgentState(
            sub=agent.sub.init(sub_actor, sub_critic), meta=agent.meta.init(meta_actor, meta_critic)
        )
        one = lambda tree: jax.tree_util.tree_map(lambda x: x[0], tree)  # noqa: E731
        ts = TrainState(
            agent=state,
            sub_buffer=replay.init(one(sub_tr), cfg.sub_buffer),
            meta_buffer=replay.init(one(meta_tr), cfg.meta_buffer),
            key=key,
            iteration=jnp.zeros((), jnp.int32),
            kept=KeptPolicy(
                state.sub.actor,
                state.meta.actor,
                jnp.asarray(-jnp.inf, jnp.float32),  # not weak-typed: as the chunk returns it
                jnp.zeros((), jnp.int32),
            ),
        )
        return ts, pretrained

    def init_critics(key, learner, learner_state, transitions):
        keys = jax.random.split(key, learner.config.num_critics)
        action = learner.critic_action(learner_state, transitions.actor_obs, transitions.action)
        make = lambda k: init_critic(k, learner.critic, transitions.obs, action)  # noqa: E731
        return jax.vmap(make)(keys)

    def learn(learner, learner_state, buffer, key, num_updates, update_actor):
        def body(carry, k):
            key_batch, key_update = jax.random.split(k)
            batch = replay.sample(buffer, key_batch, learner.config.batch_size)
            return learner.update(carry, batch, key_update, update_actor)

        return jax.lax.scan(body, learner_state, jax.random.split(key, num_updates))

    def iteration(ts: TrainState, _) -> tuple[TrainState, dict]:
        key, key_roll, key_sub, key_meta, key_eval = jax.random.split(ts.key, 5)
        progress = jnp.minimum(ts.iteration / max(cfg.iterations - 1, 1), 1.0)
        explore = 1.0 - (1.0 - cfg.final_noise) * progress
        episodes, greedy, meta_mask = rollouts(ts.agent, key_roll, explore, key_eval)
        finite = finite_episodes(episodes)
        sub_buffer = replay.add(ts.sub_buffer, flat(episodes.sub), per_step(finite, episodes.sub))
        meta_feeds = per_step(finite, episodes.meta) & meta_mask.reshape(-1)
        meta_buffer = replay.add(ts.meta_buffer, flat(episodes.meta), meta_feeds)
        move = ts.iteration >= cfg.actor_delay
        sub, sub_metrics = learn(
            agent.sub, ts.agent.sub, sub_buffer, key_sub, cfg.sub_updates, move
        )
        meta, meta_metrics = ts.agent.meta, {}
        if agent.config.hierarchical:
            meta, meta_metrics = learn(
                agent.meta, meta, meta_buffer, key_meta, cfg.meta_updates, move
            )
        state = AgentState(sub=sub, meta=meta)
        explored = jax.vmap(metrics_fn)(episodes)
        explored = jax.tree_util.tree_map(lambda v: jnp.where(finite, v, jnp.nan), explored)
        metrics = {
            "nonfinite_episodes": jnp.sum(~finite).astype(jnp.float32),
            "explore_return": jnp.mean(jnp.sum(episodes.extrinsic, axis=-1)),
            "eval_return": jnp.sum(greedy.extrinsic),
            **metrics_fn(greedy),
            **{f"explore_{k}": jnp.nanmean(v) for k, v in explored.items()},
            **{f"r_{k}": v for k, v in greedy.reward_terms.items()},
            **{f"sub_{k}": jnp.mean(v) for k, v in sub_metrics.items()},
            **{f"meta_{k}": jnp.mean(v) for k, v in meta_metrics.items()},
        }
        new = TrainState(
            agent=state,
            sub_buffer=sub_buffer,
            meta_buffer=meta_buffer,
            key=key,
            iteration=ts.iteration + 1,
            kept=keep_better(ts.kept, ts.agent, metrics["eval_return"], ts.iteration),
        )
        return new, metrics

    def chunk(ts: TrainState) -> tuple[TrainState, dict]:
        return jax.lax.scan(iteration, ts, length=cfg.chunk_iterations)

    return Trainer(init=init, chunk=chunk)
