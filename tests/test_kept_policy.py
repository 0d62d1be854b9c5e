"""The kept policy (``train.KeptPolicy``): per seed, the actors of the best greedy return seen."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from test_exploration import _agent

from hdmpjax.training.train import kept_states, make_trainer


def test_kept_actors_are_those_of_the_best_greedy_return_and_reproduce_it():
    cfg, demo, agent, sub, meta = _agent(False)

    def reward(t, x, xd, info):  # speed and distance to the demo's end
        return {"r": -jnp.sum(xd**2) - jnp.sum((x - demo[-1]) ** 2)}

    metrics = lambda episode: {"end": episode.positions[-1, 0]}  # noqa: E731
    x0 = jnp.asarray(demo[0], jnp.float32)
    train = dataclasses.replace(cfg.train, iterations_per_chunk=6, actor_delay=1, sub_updates=8)
    trainer = make_trainer(agent, reward, metrics, x0, train)
    ts, _ = jax.jit(trainer.init)(jax.random.PRNGKey(0), sub, meta)
    ts, logged = jax.jit(trainer.chunk)(ts)
    returns = np.asarray(logged["eval_return"])
    assert np.ptp(returns) > 0  # the actors moved: the greedy return changed
    assert float(ts.kept.eval_return) == returns.max()
    assert int(ts.kept.iteration) == int(np.argmax(returns))
    # without a plant the greedy episode is deterministic: the kept actors give that return again
    kept = kept_states(ts).agent
    again = agent.episode(kept, reward, x0, jax.random.PRNGKey(9), 0.0)
    np.testing.assert_allclose(float(jnp.sum(again.extrinsic)), returns.max(), rtol=1e-5)
    if int(ts.kept.iteration) == 0:  # iteration 0 ran the pre-trained actors
        leaves = jax.tree_util.tree_leaves(kept.sub.actor)
        prior = jax.tree_util.tree_leaves(ts.agent.sub.prior_actor)
        assert all(np.array_equal(a, b) for a, b in zip(leaves, prior, strict=True))
