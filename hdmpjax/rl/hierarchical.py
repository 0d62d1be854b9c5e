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

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array

from hdmpjax.dmp import transformation
from hdmpjax.dmp.transformation import DMPState, DMPSystem
from hdmpjax.rl.ddpg import DDPG, DDPGState, Transition, axis_factors


@dataclasses.dataclass(frozen=True)
class HierarchyConfig:
    """Options and exploration of the hierarchical (or flat) agent."""

    segment_ends: tuple[int, ...] = (20, 55, 100)
    """Step at which each option ends; the last is the episode length."""
    hierarchical: bool = True
    """False: flat DDPG (one option, the demo's goal, extrinsic reward, no meta-controller)."""
    sub_noise: float = 0.3
    """Exploration std of the forcing term, relative to the pre-trained actor's output std."""
    meta_noise: float = 0.02
    """Exploration std of the goals [m]."""
    noise_correlation: float = 0.9
    """AR(1) coefficient of the forcing-term noise from step to step (0 = white)."""
    speed_weight: float = 1e-2
    """Weight of |xd|^2 dt in the intrinsic reward (paper eq. 6)."""
    goal_weight: float = 10.0
    """Weight of the option's terminal distance to its goal in the intrinsic reward."""
    task_weight: float = 0.0
    """Weight of the task's (extrinsic) reward of each step in the intrinsic one (0: the
    sub-controller sees only its goal and the speed term; > 0 it also pays, e.g., eq. 5's path
    length, which the shape of its forcing term decides)."""
    length_unit: float = 1.0
    """Unit [m] of the position dimensions (the first three) in the intrinsic reward: its speed
    and goal terms are taken of ``x / length_unit`` there, the other dimensions (orientation,
    gripper) unscaled. Pick-and-place sets 0.01 to match eq. 7's centimetres."""
    meta_monte_carlo: bool = False
    """True: the meta-critic regresses on each option's Monte-Carlo return-to-go
    ``G_k = sum_{j >= k} gamma^(j - k) R_j`` of the episode (stored as the reward with discount
    0) instead of bootstrapping ``R_k + gamma Q'(s_{k+1}, pi'(s_{k+1}))``. The meta level has one
    decision per option (5 in pick-and-place): the bootstrap adds the target critic's error at
    every one of them, while the return is measured exactly (its only noise the later options'
    exploration)."""
    option_noise: tuple[float, ...] = ()
    """Factors of ``meta_noise`` per option (empty: 1 for every option). Pick-and-place explores
    its two via-points ("lifted", "before the shelf"), which eq. 7 does not tie to a point,
    wider than the grasp, release and destination goals, which it does (10 per cm)."""
    goal_axis_noise: tuple[float, ...] = ()
    """Factors of the goal noise per leading goal dimension (empty: 1; the rest keep 1), on top
    of ``option_noise``: e.g. ``(1, 1, 0.2)`` explores a goal's height 5x less than its
    horizontal position."""
    option_prior: tuple[float, ...] = ()
    """Factors of the meta learner's ``prior_weight`` per option (empty: 1 for every option):
    the proximal term then holds the goals that eq. 7 ties to points and lets the via-points
    move (``DDPG.prior_scale``, built by ``training.builder``)."""
    split_exploration: bool = False
    """True: half of each iteration's exploring episodes explore the meta level only (the goal of
    one option, taking the options in turn, with the sub-controller greedy) and only they feed
    the meta buffer; the other half explore the forcing terms only (goals greedy). With both
    levels exploring at once, the return that the meta-critic regresses on carries the speed
    cost of the forcing noise of every option (pick-and-place, cm: greedy -36, exploring -97),
    which buries the few return units that a centimetre of goal is worth; with one goal moved
    and the rest of the episode greedy, an option's Monte-Carlo return is a function of that
    goal alone (and of the object's start noise)."""
    greedy_tail: bool = True
    """With ``split_exploration`` and ``meta_monte_carlo``: an episode that moves option j's goal
    feeds the meta buffer its options k >= j only, whose return-to-go is that of the greedy
    continuation. An earlier option's return-to-go carries option j's exploration, which that
    option's critic input (its state and its own, greedy, goal) cannot see: at a zero goal offset
    the critic then regresses on returns lowered by the later options' noise, and off it on clean
    ones, and it learns a dip of ~3 return (cm) at exactly the greedy goal, whose slopes (10x the
    true gradient at the via-points) the meta-actor follows (docs/BENCHMARKS.md, "the
    meta-critic's dip at the greedy goal"). False: every option of those episodes."""
    noise_groups: tuple[int, ...] = ()
    """Group of each option's goal noise (empty: each option its own). Options of one group are
    explored together: with ``split_exploration`` one episode moves all of them (the episodes
    take the groups in turn), and their goals get one shared draw (times each option's
    ``option_noise``). With ``greedy_tail`` such an episode feeds the options from the group's
    first one on: the first one's return-to-go then carries the others' offset, the same as its
    own, a function of its goal alone. Pick-and-place's shortcut moves its two via-points at
    once; grouping them, ``(0, 1, 1, 2, 3)``, was measured and made the path longer, so it is not
    a default (docs/BENCHMARKS.md, "the via-points explored together")."""
    meta_phase_basis: bool = False
    """False: the meta-actor sees the canonical phase ``s`` (the paper's input, one number). True:
    it sees ``s`` through one Gaussian bump per option, centred at the option's start phase
    ``s_k`` (width 0.35 of the gap to the nearest other start, so a bump is under 0.02 at its
    neighbours), the DMP's own kind of basis on the same input, so that each option's goal has
    first-layer weights of its own. Measured on pick-and-place without physics
    (docs/BENCHMARKS.md, "the seed that will not improve"): with the pick-and-place defaults the
    two seeds gain +6.3 / +4.0 over the pre-trained return against +5.6 / +6.1 from ``s``, no
    better; not a default."""
    meta_dims: int = -1
    """How many leading goal dimensions the meta-controller picks (-1: all). The others are the
    demonstration's option goals: with 3, the pick-and-place meta picks goal positions only, as
    the paper's does (sec. V-C: "the goal positions ... for grasping, releasing, and the
    destination"), and the tool orientation and gripper goals stay the demo's."""

    @property
    def num_steps(self) -> int:
        return self.segment_ends[-1]

    @property
    def segment_starts(self) -> tuple[int, ...]:
        return (0, *self.segment_ends[:-1])

    def schedule(self) -> tuple[np.ndarray, ...]:
        """Per step: (t, option index, step within the option, option length)."""
        starts, ends = np.array(self.segment_starts), np.array(self.segment_ends)
        t_all = np.arange(self.num_steps)
        seg = np.searchsorted(ends, t_all, side="right")
        return t_all, seg, t_all - starts[seg], (ends - starts)[seg]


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
            factor = 1.0 if not cfg.option_noise else jnp.asarray(cfg.option_noise)[k]
            if cfg.noise_groups:  # the same draw for every option of k's group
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


def start_phases(cfg: HierarchyConfig, alpha: float) -> np.ndarray:
    """(K,) the canonical phase ``s_k = exp(-alpha t_k / T)`` at each option's start."""
    return np.exp(-alpha * np.asarray(cfg.segment_starts) / cfg.num_steps)


def meta_actor_input(cfg: HierarchyConfig, alpha: float, s: Array) -> Array:
    """The meta-actor's input from phases ``s`` of shape (..., 1): ``s`` itself, or with
    ``cfg.meta_phase_basis`` the (..., K) bumps ``exp(-(s - s_k)^2 / (2 w_k^2))``, ``w_k`` 0.35
    of the gap from ``s_k`` to the nearest other start phase."""
    if not cfg.meta_phase_basis or len(cfg.segment_ends) < 2:
        return s
    centres = start_phases(cfg, alpha)
    gaps = np.abs(centres[:, None] - centres[None, :]) + np.diag(np.full(len(centres), np.inf))
    lead = (1,) * (s.ndim - 1)
    width = jnp.asarray(0.35 * gaps.min(axis=1), s.dtype).reshape(*lead, -1)
    return jnp.exp(-0.5 * ((s - jnp.asarray(centres, s.dtype).reshape(*lead, -1)) / width) ** 2)


def option_of_meta_input(cfg: HierarchyConfig, alpha: float, obs: Array) -> Array:
    """The option index of meta-actor inputs (..., 1 or K) made by ``meta_actor_input``."""
    if obs.shape[-1] > 1:
        return jnp.argmax(obs, axis=-1)
    lead = (1,) * (obs.ndim - 1)
    phases = jnp.asarray(start_phases(cfg, alpha), obs.dtype).reshape(*lead, -1)
    return jnp.argmin(jnp.abs(obs - phases), axis=-1)
