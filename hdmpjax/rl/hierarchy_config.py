"""The hierarchical agent's configuration (``HierarchyConfig``: options, exploration, the
per-option and per-axis factors) and the meta-actor's input from the canonical phase."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
from jax import Array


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
    option_noise: tuple[float | tuple[float, ...], ...] = ()
    """Factors of ``meta_noise`` per option (empty: 1 for every option); an entry may be a
    tuple, that option's factors per leading goal dimension (``option_axis_table``).
    Pick-and-place explores its two via-points ("lifted", "before the shelf"), which eq. 7 does
    not tie to a point, wider than the grasp, release and destination goals, which it does (10
    per cm)."""
    goal_axis_noise: tuple[float, ...] = ()
    """Factors of the goal noise per leading goal dimension (empty: 1; the rest keep 1), on top
    of ``option_noise``: e.g. ``(1, 1, 0.2)`` explores a goal's height 5x less than its
    horizontal position. Pick-and-place's default, with the heights held by ``meta.prior_axes``
    (docs/BENCHMARKS.md, "the via-points free in x-y, held in height")."""
    option_prior: tuple[float | tuple[float, ...], ...] = ()
    """Factors of the meta learner's ``prior_weight`` per option (empty: 1 for every option; an
    entry may be a tuple of per-axis factors, as in ``option_noise``):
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
    shared_group_draw: bool = True
    """With ``noise_groups``: True, the options of a group get one shared draw; False, each its
    own (the group's options still explore in the same episodes). A shared draw moves the two
    via-points the same way, while pick-and-place's shortcut moves them in different directions
    (the lifted point down, the before-shelf point back). Own draws were measured there and do
    not help either (docs/BENCHMARKS.md, "every iteration counts")."""
    meta_share: float = 0.5
    """With ``split_exploration``: the share of each iteration's episodes that explore the goals
    (the first ``floor(meta_share * num_envs)``); the rest explore the forcing terms. 0.75 on
    pick-and-place was measured and is no better than 0.5."""
    option_turns: tuple[int, ...] = ()
    """With ``split_exploration``: how many of the goal-exploring episodes each option (or each
    of ``noise_groups``, in the order of their labels) takes per cycle (empty: one each).
    ``(1, 3, 3, 1, 1)`` gives pick-and-place's two via-points, which eq. 7 ties to no point and
    the meta-critic must learn over 3 cm, three times the episodes of each other goal; measured,
    it made the path longer, so it is not a default (docs/BENCHMARKS.md)."""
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


def option_axis_table(values: tuple, dim: int) -> np.ndarray:
    """(K, dim) factors per option and goal dimension from a per-option tuple whose entries are a
    number (every dimension) or a tuple of the leading dimensions' factors (the rest 1): e.g.
    ``(1, (3, 3, 15), 3)`` explores option 1's height (counted from 0) 5x more than its x and y."""
    rows = []
    for k, value in enumerate(values):
        if isinstance(value, (tuple, list)):
            if len(value) > dim:
                raise ValueError(f"option {k} has {len(value)} per-axis factors for a {dim}-D goal")
            rows.append(tuple(float(v) for v in value) + (1.0,) * (dim - len(value)))
        else:
            rows.append((float(value),) * dim)
    return np.asarray(rows, np.float32).reshape(len(values), dim)


def has_axis_entries(values: tuple) -> bool:
    """Whether a per-option tuple gives any option per-axis factors."""
    return any(isinstance(value, (tuple, list)) for value in values)


def option_prior_scale(hcfg: HierarchyConfig, alpha: float, dim: int | None = None):
    """``obs -> factor``: ``hcfg.option_prior[k]`` for the meta observations of option ``k``
    (the meta actor sees the phase ``s_k = exp(-alpha t_k / T)`` at the option's start, or its
    bumps: ``option_of_meta_input``); None where no factors are set. Where an
    entry gives per-axis factors (``option_axis_table``, goal dimension ``dim``) the factor is
    ``(batch, dim)``, else ``(batch,)``."""
    if not hcfg.option_prior or not hcfg.hierarchical:
        return None
    if has_axis_entries(hcfg.option_prior):
        if dim is None:
            raise ValueError("per-axis hierarchy.option_prior entries need the goal dimension")
        factors = jnp.asarray(option_axis_table(hcfg.option_prior, dim))
    else:
        factors = jnp.asarray(hcfg.option_prior, jnp.float32)

    def scale(obs):
        return factors[option_of_meta_input(hcfg, alpha, obs)]

    return scale
