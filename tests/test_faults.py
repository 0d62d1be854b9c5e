"""Faults inside the compiled training step: a non-finite episode never reaches the buffers."""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hdmpjax.demo.generators import viapoint_line
from hdmpjax.overrides import apply_overrides
from hdmpjax.training.builder import make_run
from hdmpjax.training.viapoint import ViaPointConfig

TINY = [
    "seeds=1",
    "pretrain_iters=500",
    "goal_copies=1",
    "train.num_envs=8",
    "train.iterations=2",
    "train.iterations_per_chunk=2",
    "train.sub_updates=4",
    "train.meta_updates=4",
    "train.actor_delay=0",
    "train.sub_buffer=2000",
    "train.meta_buffer=100",
]


class PoisonPlant(NamedTuple):
    """Tracks the reference exactly, except that about half of the episodes (drawn at reset)
    turn NaN from step 30 on: the injected fault of a physics blow-up."""

    def reset(self, key):
        return jnp.zeros((), jnp.int32), jax.random.bernoulli(key, 0.5)

    def step(self, state, reference):
        t, poisoned = state
        bad = poisoned & (t >= 30)
        return (t + 1, poisoned), jnp.where(bad, jnp.nan, reference)

    def info(self, state):
        return {"poisoned": state[1].astype(jnp.float32)}


def test_nonfinite_episodes_are_counted_and_kept_out_of_the_replay_buffers():
    cfg = apply_overrides(ViaPointConfig(), TINY)
    demo = viapoint_line(cfg.demo_seed).position
    _, init, chunk, _ = make_run(cfg, demo, True, plant=PoisonPlant())
    states, _, _ = init(jax.random.split(jax.random.PRNGKey(3), cfg.seeds))
    states, metrics = chunk(states)
    bad = np.asarray(metrics["nonfinite_episodes"])  # (seeds, iterations)
    assert np.all(bad > 0) and np.all(bad < cfg.train.num_envs), bad
    for buffer in (states.sub_buffer, states.meta_buffer):
        filled = int(buffer.size[0])
        for x in jax.tree_util.tree_leaves(buffer.data):
            assert np.isfinite(np.asarray(x)[0, :filled]).all()
    # only the finite episodes' transitions were written: size = finite episodes x steps
    finite = int(cfg.train.iterations * cfg.train.num_envs - bad.sum())
    assert int(states.sub_buffer.size[0]) == finite * cfg.task.num_steps
    params = jax.tree_util.tree_leaves(states.agent)
    assert all(
        np.isfinite(np.asarray(x)).all() for x in params if jnp.issubdtype(x.dtype, jnp.floating)
    )
    assert np.all(np.isfinite(np.asarray(metrics["explore_goal_dist"])))


def test_meta_dims_keeps_the_demo_goals_past_the_first_dims():
    """``hierarchy.meta_dims=1``: the meta-controller's exploring goals (in its replay buffer)
    change only their first coordinate; the rest are exactly the demonstration's option goals.
    With the default (-1, all) the exploration moves every coordinate."""
    demo = viapoint_line(0).position
    for dims in (1, -1):
        cfg = apply_overrides(ViaPointConfig(), [*TINY, f"hierarchy.meta_dims={dims}"])
        agent, init, chunk, _ = make_run(cfg, demo, True)
        states, _, _ = init(jax.random.split(jax.random.PRNGKey(3), cfg.seeds))
        states, _ = chunk(states)
        filled = int(states.meta_buffer.size[0])
        goals = np.asarray(states.meta_buffer.data.action)[0, :filled]  # (n, D)
        options = np.asarray(agent.option_goals)  # (K, D)
        gap = np.abs(goals[:, None, 1:] - options[None, :, 1:]).sum(-1).min(axis=1)
        if dims == 1:
            assert filled > 0 and np.all(gap == 0.0)
            assert np.abs(goals[:, None, :1] - options[None, :, :1]).min(axis=1).max() > 1e-4
        else:
            assert np.all(gap > 1e-4)
