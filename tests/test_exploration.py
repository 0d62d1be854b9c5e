"""Split exploration of the hierarchical agent: goal noise per option, forcing noise apart."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hdmpjax.demo.generators import viapoint_line
from hdmpjax.rl.hierarchical import AgentState
from hdmpjax.rl.networks import init_actor
from hdmpjax.training.builder import build
from hdmpjax.training.train import make_trainer
from hdmpjax.training.viapoint import ViaPointConfig


def _agent(split: bool, greedy_tail: bool = True, **hierarchy):
    cfg = ViaPointConfig(goal_copies=1)
    cfg = dataclasses.replace(
        cfg,
        hierarchy=dataclasses.replace(
            cfg.hierarchy,
            split_exploration=split,
            meta_monte_carlo=split,
            greedy_tail=greedy_tail,
            **hierarchy,
        ),
        train=dataclasses.replace(
            cfg.train, num_envs=6, sub_updates=1, meta_updates=1, sub_buffer=2000, meta_buffer=60
        ),
    )
    demo = viapoint_line(0).position
    agent, targets = build(cfg, demo, True)
    key_sub, key_meta = jax.random.split(jax.random.PRNGKey(0))
    sub = init_actor(key_sub, agent.sub.actor, targets.sub_inputs, targets.sub_targets)
    meta = init_actor(key_meta, agent.meta.actor, targets.meta_inputs, targets.meta_targets)
    return cfg, demo, agent, sub, meta


def _reward(t, x, xd, info):
    return {"r": -jnp.sum(xd**2)}


def _untrained(agent, sub, meta) -> AgentState:
    """The pre-trained actors with empty critics (enough to run episodes)."""
    empty = {"params": {}}
    return AgentState(sub=agent.sub.init(sub, empty), meta=agent.meta.init(meta, empty))


def _one_chunk(split: bool, greedy_tail: bool = True, **hierarchy):
    """The training state after one one-iteration chunk of ``_agent``'s trainer."""
    cfg, demo, agent, sub, meta = _agent(split, greedy_tail, **hierarchy)
    metrics = lambda episode: {"end": episode.positions[-1, 0]}  # noqa: E731
    x0 = jnp.asarray(demo[0], jnp.float32)
    cfg_train = dataclasses.replace(cfg.train, iterations_per_chunk=1)
    trainer = make_trainer(agent, _reward, metrics, x0, cfg_train)
    ts, _ = jax.jit(trainer.init)(jax.random.PRNGKey(0), sub, meta)
    return jax.jit(trainer.chunk)(ts)[0]


def test_goal_noise_of_one_option_leaves_the_rest_of_the_episode_greedy():
    cfg, demo, agent, sub, meta = _agent(True)
    state = _untrained(agent, sub, meta)
    x0, key = jnp.asarray(demo[0], jnp.float32), jax.random.PRNGKey(3)
    greedy = agent.episode(state, _reward, x0, key, 0.0)
    second = agent.episode(state, _reward, x0, key, jnp.asarray([0.0, 1.0, 0.0, 0.0]))
    moved = np.linalg.norm(np.asarray(second.goals - greedy.goals), axis=-1)
    assert moved[0] == 0.0 and moved[1] > 1e-3 and moved[2] == 0.0  # only option 1's goal
    start = cfg.task.segment_ends[0]
    np.testing.assert_array_equal(second.positions[: start + 1], greedy.positions[: start + 1])


def test_split_exploration_feeds_the_meta_buffer_from_half_the_episodes_only():
    # 6 episodes of 3 options; split: episodes 0-2 move the goal of option 0, 1, 2, and with the
    # greedy tail each feeds its moved option and the later ones only (3 + 2 + 1 transitions)
    for split, tail, expected in ((False, True, 6 * 3), (True, False, 3 * 3), (True, True, 6)):
        ts = _one_chunk(split, tail)
        assert int(ts.meta_buffer.size) == expected  # 3 options per episode
        if split:  # Monte-Carlo option returns: stored with discount 0
            assert np.all(np.asarray(ts.meta_buffer.data.discount[:expected]) == 0.0)
        if split and tail:  # the stored phases: options 0, 1, 2 | 1, 2 | 2 (packed in order)
            phase = np.asarray(ts.meta_buffer.data.actor_obs[:expected, 0])
            first, second, third = phase[0], phase[1], phase[2]
            np.testing.assert_allclose(phase, [first, second, third, second, third, third])


def test_noise_groups_move_their_options_together_and_feed_from_the_groups_first_option():
    def offsets(groups, shared=True):
        # goal offsets from greedy when only option 1 explores, and when only option 2 does:
        # either way the options before it are greedy, so the offset is that option's draw
        cfg, demo, agent, sub, meta = _agent(
            True, noise_groups=groups, option_noise=(1, 1, 2), shared_group_draw=shared
        )
        state = _untrained(agent, sub, meta)
        x0, key = jnp.asarray(demo[0], jnp.float32), jax.random.PRNGKey(3)
        greedy = agent.episode(state, _reward, x0, key, 0.0).goals
        first = agent.episode(state, _reward, x0, key, jnp.asarray([0.0, 1.0, 0.0, 0.0])).goals
        second = agent.episode(state, _reward, x0, key, jnp.asarray([0.0, 0.0, 1.0, 0.0])).goals
        return np.asarray(first - greedy)[1], np.asarray(second - greedy)[2]

    first, second = offsets((0, 1, 1))
    assert np.linalg.norm(first) > 1e-3
    np.testing.assert_allclose(second, 2.0 * first, rtol=1e-4, atol=1e-7)  # one draw, factor 2
    for groups, shared in (((), True), ((0, 1, 1), False)):  # draws of their own
        first, second = offsets(groups, shared)
        assert np.linalg.norm(first) > 1e-3 and np.linalg.norm(second - 2.0 * first) > 1e-3

    # 6 episodes take the groups {0}, {1, 2} in turn: the meta-exploring episodes 0-2 move
    # option 0 | options 1 and 2 | option 0 and, with the greedy tail, store 3 + 2 + 3
    assert int(_one_chunk(True, noise_groups=(0, 1, 1)).meta_buffer.size) == 3 + 2 + 3


def test_option_turns_and_meta_share_set_which_episodes_explore_which_goal():
    # 6 episodes of 3 options, greedy tail: an episode moving option j stores 3 - j transitions.
    # turns (2, 1, 1): the 3 meta episodes move options 0, 0, 1 (3 + 3 + 2); share 1: all six
    # episodes explore goals, options 0, 1, 2, 0, 1, 2 (3 + 2 + 1, twice)
    assert int(_one_chunk(True, option_turns=(2, 1, 1)).meta_buffer.size) == 3 + 3 + 2
    assert int(_one_chunk(True, meta_share=1.0).meta_buffer.size) == 2 * (3 + 2 + 1)
    with pytest.raises(ValueError, match="option_turns must be 3 positive counts"):
        _agent(True, option_turns=(1, 0, 1))
    with pytest.raises(ValueError, match="meta_share must be in"):
        _agent(True, meta_share=0.0)


def test_goal_axis_noise_scales_each_goal_dimension_of_the_draw():
    """``hierarchy.goal_axis_noise=(1, 0.25)``: the same draw, its second dimension a quarter and
    the dimensions past the tuple unscaled."""

    full, scaled = _option_1_offset(), _option_1_offset(goal_axis_noise=(1.0, 0.25))
    assert np.all(np.abs(full) > 1e-4), full
    factors = np.ones_like(full)
    factors[1] = 0.25
    np.testing.assert_allclose(scaled, full * factors, rtol=1e-4, atol=1e-7)


def _option_1_offset(**hierarchy):
    """Option 1's goal in an episode that explores only option 1, less the greedy one."""
    cfg, demo, agent, sub, meta = _agent(True, **hierarchy)
    state = _untrained(agent, sub, meta)
    x0, key = jnp.asarray(demo[0], jnp.float32), jax.random.PRNGKey(3)
    greedy = agent.episode(state, _reward, x0, key, 0.0).goals
    moved = agent.episode(state, _reward, x0, key, jnp.asarray([0.0, 1.0, 0.0, 0.0])).goals
    return np.asarray(moved - greedy)[1]


def test_an_options_per_axis_noise_scales_only_that_options_draw():
    """``hierarchy.option_noise=(1, (1, 0.25), 1, 1)``: option 1's draw has its second dimension
    a quarter, as ``goal_axis_noise=(1, 0.25)`` gives every option."""

    full, scaled = _option_1_offset(), _option_1_offset(option_noise=(1, (1.0, 0.25), 1))
    assert np.all(np.abs(full) > 1e-4), full
    factors = np.ones_like(full)
    factors[1] = 0.25
    np.testing.assert_allclose(scaled, full * factors, rtol=1e-4, atol=1e-7)
    with pytest.raises(ValueError, match="option_prior has 4 values for option 1 of a 3-D"):
        _agent(True, option_prior=(1, (1, 1, 1, 1), 1))


def test_a_per_axis_setting_longer_than_the_goal_is_named():
    with pytest.raises(ValueError, match="hierarchy.goal_axis_noise has 4 values for a 3-D"):
        _agent(True, goal_axis_noise=(1, 1, 1, 1))


@pytest.mark.parametrize("name", ["option_noise", "option_prior", "noise_groups"])
def test_a_per_option_setting_of_the_wrong_length_is_named(name):
    with pytest.raises(ValueError, match=f"hierarchy.{name} has 2 values for 3 options"):
        _agent(True, **{name: (1, 1)})


def test_a_batch_of_episodes_as_one_scan_is_the_vmapped_episode_bit_for_bit():
    """``HierarchicalAgent.episodes`` (one scan of the vmapped step, what training and the
    evaluation run) gives every output of ``vmap(episode)``, exactly, exploring or greedy."""
    _, demo, agent, sub, meta = _agent(False)
    state = _untrained(agent, sub, meta)
    x0 = jnp.asarray(demo[0], jnp.float32)
    keys = jax.random.split(jax.random.PRNGKey(5), 3)
    explore = jnp.asarray([[1.0] * 4, [0.0] * 4, [0.0, 1.0, 0.0, 0.5]])
    vmapped = jax.jit(jax.vmap(lambda k, e: agent.episode(state, _reward, x0, k, e)))(keys, explore)
    scanned = jax.jit(lambda: agent.episodes(state, _reward, x0, keys, explore))()
    leaves, again = jax.tree_util.tree_leaves(vmapped), jax.tree_util.tree_leaves(scanned)
    assert len(leaves) == len(again) > 10
    for a, b in zip(leaves, again, strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert np.ptp(np.asarray(scanned.positions[:, -1, 0])) > 0  # the episodes differ
