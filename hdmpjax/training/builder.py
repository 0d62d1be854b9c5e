"""The generic builder of every HRL experiment: the hierarchical or flat agent from the config
they share (``HRLConfig``, ``training.hrl_config``; ``build``) and its compiled ``init`` /
``chunk`` / ``evaluate`` vmapped over seeds (``make_run``).

Pure parts only: building the agent, pre-training its actors on the demonstration, and the
compiled training chunk. ``training.runner`` runs the host loop (logging, checkpoints, figures).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from hdmpjax.rl.ddpg import DDPG
from hdmpjax.rl.hierarchical import HierarchicalAgent
from hdmpjax.rl.hierarchy_config import meta_actor_input, option_prior_scale
from hdmpjax.rl.networks import Actor, make_critic, network_dtype
from hdmpjax.rl.pretrain import option_targets
from hdmpjax.rl.regression import fit_actors
from hdmpjax.training import devices
from hdmpjax.training.hrl_config import HRLConfig, check_buffer, pretrain_settings
from hdmpjax.training.train import make_trainer


def build(cfg: HRLConfig, demo: np.ndarray, hierarchical: bool, plant=None):
    """The agent and its pre-training targets for a (T + 1, D) demonstration.

    ``cfg.task`` provides ``segment_ends``, ``num_steps``, ``dt``, ``reward(goal, t, x, xd)`` and
    ``distances(positions, goal)``; ``plant`` optionally tracks the DMP (``HierarchicalAgent``).
    """
    system = cfg.dmp.system()
    ends = cfg.task.segment_ends if hierarchical else (cfg.task.num_steps,)
    hcfg = dataclasses.replace(cfg.hierarchy, segment_ends=ends, hierarchical=hierarchical)
    if hierarchical:
        for name in ("option_noise", "option_prior", "noise_groups"):
            values = getattr(hcfg, name)
            if values and len(values) != len(ends):
                count = f"{len(values)} values for {len(ends)} options"
                raise ValueError(f"hierarchy.{name} has {count}")
        groups = len(set(hcfg.noise_groups)) if hcfg.noise_groups else len(ends)
        turns = hcfg.option_turns
        if turns and (len(turns) != groups or min(turns) < 1):
            raise ValueError(
                f"hierarchy.option_turns must be {groups} positive counts (one per option or "
                f"noise group), got {turns}"
            )
        if not 0.0 < hcfg.meta_share <= 1.0:
            raise ValueError(f"hierarchy.meta_share must be in (0, 1], got {hcfg.meta_share}")
    dim = demo.shape[1]
    for name in ("option_noise", "option_prior"):
        for k, value in enumerate(getattr(hcfg, name)):
            if isinstance(value, (tuple, list)) and len(value) > dim:
                count = f"{len(value)} values for option {k} of a {dim}-D demonstration"
                raise ValueError(f"hierarchy.{name} has {count}")
    for name, values in (("hierarchy.goal_axis_noise", hcfg.goal_axis_noise),
                         ("sub.prior_axes", cfg.sub.prior_axes),
                         ("meta.prior_axes", cfg.meta.prior_axes)):  # fmt: skip
        if len(values) > dim:
            raise ValueError(f"{name} has {len(values)} values for a {dim}-D demonstration")
    targets = option_targets(
        system, demo, cfg.task.dt, ends, cfg.dmp.min_amplitude, cfg.goal_jitter, cfg.goal_copies
    )
    phases = targets.meta_inputs  # (K, 1) the start phases; the meta actor's input from them
    targets = targets._replace(meta_inputs=meta_actor_input(hcfg, system.alpha, phases))
    agent = HierarchicalAgent(
        sub=DDPG(
            Actor(action_dim=dim, dtype=network_dtype(cfg.sub)), make_critic(cfg.sub, dim), cfg.sub
        ),
        meta=DDPG(
            Actor(action_dim=dim, dtype=network_dtype(cfg.meta)),
            make_critic(cfg.meta, dim, hcfg.meta_dims),
            cfg.meta,
            low=jnp.asarray(demo.min(axis=0) - cfg.goal_margin, jnp.float32),
            high=jnp.asarray(demo.max(axis=0) + cfg.goal_margin, jnp.float32),
            prior_scale=option_prior_scale(hcfg, system.alpha, dim),
        ),
        system=system,
        config=hcfg,
        dt=cfg.task.dt,
        scaled=targets.scaled,
        fixed_goal=jnp.asarray(demo[-1], jnp.float32),
        option_goals=targets.meta_targets,
        spans=targets.spans,
        plant=plant,
    )
    return agent, targets


def pretrain_problems(agent: HierarchicalAgent, targets, key_sub: Array, key_meta: Array) -> list:
    """``fit_actors``' problems of pre-training (paper sec. III-A): the sub-actor onto the
    options' forcing targets, the meta-actor onto the options' goals (``option_targets``)."""
    return [
        (key_sub, agent.sub.actor, targets.sub_inputs, targets.sub_targets),
        (key_meta, agent.meta.actor, targets.meta_inputs, targets.meta_targets),
    ]


class Run(NamedTuple):
    """What ``make_run`` builds: the agent and its compiled functions, all over seeds."""

    agent: Any
    init: Callable
    """``init(keys, actors=None) -> (states, pretrain_losses, pretrained_positions)``: the actors
    pre-trained on the demo, or ``actors = (sub_actors, meta_actors)`` (stacked over seeds, as
    the states hold them) taken as they are, with critics and buffers initialised for them (the
    losses then NaN)."""
    chunk: Callable
    """``chunk(states) -> (states, metrics)``: ``train.chunk_iterations`` iterations."""
    evaluate: Callable
    """``evaluate(states, keys=None) -> episodes`` of the greedy policy."""


def make_run(
    cfg: HRLConfig,
    demo: np.ndarray,
    hierarchical: bool,
    plant=None,
    reward_fn=None,
    metrics_fn=None,
    goals=None,
):
    """``init(keys) -> states``, ``chunk(states) -> (states, metrics)`` and
    ``evaluate(states, keys)``, all over seeds.

    ``reward_fn`` / ``metrics_fn`` default to ``cfg.task``'s reward and distances towards
    ``cfg.task.target`` (a new goal, V-B) or the demo's end. ``goals`` (shape (seeds, D)) gives
    each seed its own goal for those defaults instead, in the same compiled functions (V-B's four
    targets in one batch). ``evaluate`` runs the greedy policy once per key of ``keys`` (shape
    (seeds, n, 2)); without keys once per seed with its own key. Keys of shape (p, seeds, n, 2)
    with states stacked on a leading axis of p evaluate p policies in one program (their
    episodes step together, which on a GPU costs about what one policy's do).
    """
    check_buffer(cfg)
    agent, targets = build(cfg, demo, hierarchical, plant)
    target = getattr(cfg.task, "target", None)
    goal = jnp.asarray(demo[-1] if target is None else target, jnp.float32)
    if goals is None:
        goals = jnp.broadcast_to(goal, (cfg.seeds, *goal.shape))
    goals = jnp.asarray(goals, jnp.float32)
    if goals.shape[0] != cfg.seeds:
        raise ValueError(f"goals has {goals.shape[0]} rows for {cfg.seeds} seeds")
    x0 = jnp.asarray(demo[0], jnp.float32)
    mesh = devices.episode_mesh(cfg.train.devices, cfg.train.num_envs)

    def trainer_for(goal: Array):
        reward = trainer_reward(cfg, goal) if reward_fn is None else reward_fn
        metrics = metrics_fn
        if metrics is None:
            metrics = lambda episode: cfg.task.distances(episode.positions, goal)  # noqa: E731
        return reward, metrics, make_trainer(agent, reward, metrics, x0, cfg.train, mesh)

    def init_one(key: Array, goal: Array, actors=None):
        _, metrics, trainer = trainer_for(goal)
        key_sub, key_meta, key_init = jax.random.split(key, 3)
        if actors is None:  # pre-trained on the demo here
            problems = pretrain_problems(agent, targets, key_sub, key_meta)  # in one loop
            (sub_actor, sub_losses), (meta_actor, meta_losses) = fit_actors(
                problems, cfg.pretrain_iters, **pretrain_settings(cfg)
            )
            report = {"sub_loss": sub_losses[-1], "meta_loss": meta_losses[-1]}
        else:  # pre-trained elsewhere: the critics and buffers built anew
            (sub_actor, meta_actor), report = actors, {"sub_loss": jnp.nan, "meta_loss": jnp.nan}
        state, pre = trainer.init(key_init, sub_actor, meta_actor)
        report |= {f"pretrained_{k}": v for k, v in metrics(pre).items()}
        return state, report, pre.positions

    init = jax.jit(lambda keys, actors=None: jax.vmap(init_one)(keys, goals, actors))
    chunk = jax.jit(
        lambda states: jax.vmap(lambda s, g: trainer_for(g)[2].chunk(s))(states, goals),
        donate_argnums=0,
        **devices.jit_on_mesh(mesh),  # the carry on every device, the episodes spread
    )

    def greedy(state, key, goal):
        return agent.episode(state.agent, trainer_for(goal)[0], x0, key, 0.0)

    def greedy_per_key(state, keys, goal):  # one scan over the keys' episodes
        explore = jnp.zeros((keys.shape[0], len(agent.config.segment_ends) + 1))
        return agent.episodes(state.agent, trainer_for(goal)[0], x0, keys, explore)

    def over_keys(states, keys):
        return jax.vmap(greedy_per_key)(states, keys, goals)

    many = jax.jit(over_keys)
    stacked = jax.jit(jax.vmap(over_keys))  # policies on a leading axis, one program
    once = jax.jit(lambda states: jax.vmap(lambda s, g: greedy(s, s.key, g))(states, goals))

    return Run(agent, init, chunk, GreedyEvaluation(once, many, stacked))


class GreedyEvaluation(NamedTuple):
    """``evaluate(states, keys=None) -> episodes`` of the greedy policy (``make_run``): once
    per seed with its own key, once per key of ``keys`` (seeds, n, 2), or, for keys
    (p, seeds, n, 2), ``stacked``: p policies stacked on the states' leading axis, one jitted
    program whose ``lower`` compiles it ahead of time."""

    once: Callable
    many: Callable
    stacked: Callable

    def __call__(self, states, keys=None):
        if keys is None:
            return self.once(states)
        return self.stacked(states, keys) if keys.ndim == 4 else self.many(states, keys)


def trainer_reward(cfg: HRLConfig, goal: Array):
    """``reward_fn(t, x, xd, info)`` of the task, term by term, towards ``goal``."""
    return lambda t, x, xd, info: cfg.task.reward_terms(goal, t, x, xd)
