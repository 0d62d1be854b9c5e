"""The generic builder of every HRL experiment: the config they share (``HRLConfig``), the
hierarchical or flat agent from it (``build``) and its compiled ``init`` / ``chunk`` /
``evaluate`` vmapped over seeds (``make_run``).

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

from hdmpjax.dmp.transformation import DMPSystem
from hdmpjax.overrides import ConfigError, added_key
from hdmpjax.rl.ddpg import DDPG, DDPGConfig
from hdmpjax.rl.hierarchical import HierarchicalAgent
from hdmpjax.rl.hierarchy_config import (
    HierarchyConfig,
    meta_actor_input,
    option_prior_scale,
)
from hdmpjax.rl.networks import Actor, make_critic, network_dtype
from hdmpjax.rl.pretrain import option_targets
from hdmpjax.rl.regression import fit_actors
from hdmpjax.tasks.via_point import ViaPointTask
from hdmpjax.training.train import TrainConfig, make_trainer


@dataclasses.dataclass(frozen=True)
class DMPConfig:
    """Constants of the transformation system (eq. 1) and its fit."""

    K: float = 100.0
    """Spring constant."""
    D: float = 20.0
    """Damping (2 sqrt(K): critically damped)."""
    formulation: str = "unscaled"
    """'paper' ((g - x0) f), 'unscaled', 'pastor' or 'rotated' (f turned and stretched with the
    option's displacement, ``transformation``). The options use 'unscaled': when the
    meta-controller moves a goal, the paper's (g - x0) scale multiplies the shape by the ratio of
    amplitudes (5x for the first via-point here: a 0.69 m path with a 7 cm dip below the start,
    against 0.38 m unscaled, measured with goals set to the via-points; docs/BENCHMARKS.md)."""
    min_amplitude: float = 0.01
    """Dimensions whose |g - x0| is below this [m] take a unit forcing scale."""

    def system(self) -> DMPSystem:
        return DMPSystem(
            K=self.K, D=self.D, formulation=self.formulation, min_amplitude=self.min_amplitude
        )


@dataclasses.dataclass(frozen=True)
class HRLConfig:
    """What every HRL experiment configures (experiments subclass it with their own task and
    defaults); the defaults here are the via-point experiment's (paper sec. IV)."""

    seeds: int = 5
    """Independent training runs per agent (vmapped)."""
    seed: int = 0
    """Base PRNG seed."""
    demo_seed: int = 0
    """Seed of the synthetic demonstration."""
    pretrain_iters: int = 20_000
    """Adam steps of actor pre-training (eps 1e-3: paper sec. III-A)."""
    pretrain_lr: float = added_key(1e-4, since="2026-12-18")
    """Adam's step size in pre-training (the paper's 1e-4), constant, or where
    ``pretrain_lr_end`` is set the start of a cosine decay to it."""
    pretrain_lr_end: float | None = added_key(None, since="2026-12-18")
    """The step size pre-training decays to over ``pretrain_iters`` (cosine); None: constant."""
    pretrain_standardized: bool = added_key(False, since="2026-12-18")
    """Each actor output's regression error in units of its target's std (``fit_actor``): the
    paper's loss sums raw squared errors, where the largest-scale output dominates. The run's
    reported pre-training losses are then in these units."""
    goal_jitter: float = 0.03
    """Std [m] of the goal inputs' jitter in sub-actor pre-training (see ``option_targets``)."""
    goal_margin: float = 0.1
    """Goals are kept inside the demonstration's bounding box grown by this margin [m]."""
    goal_copies: int = 8
    """Jittered copies of each option's samples in sub-actor pre-training."""
    task: ViaPointTask = ViaPointTask()
    dmp: DMPConfig = DMPConfig()
    hierarchy: HierarchyConfig = HierarchyConfig(sub_noise=0.1)
    sub: DDPGConfig = DDPGConfig(prior_weight=1.0)
    meta: DDPGConfig = DDPGConfig(actor_lr=3e-4, batch_size=64)
    train: TrainConfig = TrainConfig(num_envs=64, meta_updates=32, actor_delay=30)

    def __post_init__(self):
        end = self.pretrain_lr_end
        if not (isinstance(self.pretrain_lr, float) and self.pretrain_lr > 0):
            raise ConfigError(f"pretrain_lr must be a step size > 0, got {self.pretrain_lr!r}")
        if end is not None and not (isinstance(end, (int, float)) and 0 < end <= self.pretrain_lr):
            bound = f"(0, pretrain_lr={self.pretrain_lr}]"
            raise ConfigError(f"pretrain_lr_end must be None or in {bound}, got {end!r}")


def episodes_at_once(cfg: HRLConfig, lanes: int | None = None) -> int:
    """Episodes one training iteration steps together: every lane's (``cfg.seeds`` unless
    given) ``train.num_envs`` exploring episodes and its greedy one (``train.py``'s
    ``rollouts``); what MJX-Warp's shared contact buffer must hold (``envs.for_batch``)."""
    return (cfg.seeds if lanes is None else lanes) * (cfg.train.num_envs + 1)


def pretrain_settings(cfg: HRLConfig) -> dict:
    """``fit_actor``'s keyword arguments for pre-training under ``cfg`` (after ``num_iters``)."""
    return {
        "learning_rate": cfg.pretrain_lr,
        "final_learning_rate": cfg.pretrain_lr_end,
        "standardized": cfg.pretrain_standardized,
    }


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
    agent, targets = build(cfg, demo, hierarchical, plant)
    target = getattr(cfg.task, "target", None)
    goal = jnp.asarray(demo[-1] if target is None else target, jnp.float32)
    if goals is None:
        goals = jnp.broadcast_to(goal, (cfg.seeds, *goal.shape))
    goals = jnp.asarray(goals, jnp.float32)
    if goals.shape[0] != cfg.seeds:
        raise ValueError(f"goals has {goals.shape[0]} rows for {cfg.seeds} seeds")
    x0 = jnp.asarray(demo[0], jnp.float32)

    def trainer_for(goal: Array):
        reward = trainer_reward(cfg, goal) if reward_fn is None else reward_fn
        metrics = metrics_fn
        if metrics is None:
            metrics = lambda episode: cfg.task.distances(episode.positions, goal)  # noqa: E731
        return reward, metrics, make_trainer(agent, reward, metrics, x0, cfg.train)

    def init_one(key: Array, goal: Array, actors=None):
        _, metrics, trainer = trainer_for(goal)
        key_sub, key_meta, key_init = jax.random.split(key, 3)
        if actors is None:  # pre-trained on the demo here
            problems = [
                (key_sub, agent.sub.actor, targets.sub_inputs, targets.sub_targets),
                (key_meta, agent.meta.actor, targets.meta_inputs, targets.meta_targets),
            ]  # both in one loop: on a GPU about half the time of one after the other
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
