"""The quadratic critic (normalized advantage function): a local model of the return around a few
exploring actions whose action gradient holds away from them."""

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from hdmpjax.demo.generators import viapoint_line
from hdmpjax.overrides import apply_overrides
from hdmpjax.rl.ddpg import DDPGConfig
from hdmpjax.rl.networks import QuadraticCritic, init_critic, make_critic
from hdmpjax.training.builder import make_run
from hdmpjax.training.viapoint import ViaPointConfig


def fit(critic, obs, action, target, steps=2000):
    variables = init_critic(jax.random.PRNGKey(0), critic, obs, action)
    opt = optax.adam(3e-3)

    def loss(params):
        q = critic.apply({**variables, "params": params}, obs, action)
        return jnp.mean((q - target) ** 2)

    @jax.jit
    def step(carry, _):
        params, state = carry
        grads = jax.grad(loss)(params)
        updates, state = opt.update(grads, state)
        return (optax.apply_updates(params, updates), state), None

    params = variables["params"]
    (params, _), _ = jax.lax.scan(step, (params, opt.init(params)), None, steps)
    return {**variables, "params": params}


def test_quadratic_critic_finds_an_optimum_three_exploration_widths_away():
    """Returns -1e4 |a - a*|^2 (eq. 7's scale: -9 at 3 cm) of two observations (two options),
    sampled 1 cm around the current action 0 with a* 3 cm away: the fitted critic's gradient at
    0 points at a* within 5 degrees and its maximum lies within 1 mm of a*, each option's own."""
    rng = np.random.default_rng(0)
    n, sigma = 256, 0.01
    optima = np.array([[0.03, 0.0, 0.0], [0.0, -0.02, 0.02]], np.float32)
    option = rng.integers(0, 2, n)
    obs = np.eye(2, dtype=np.float32)[option]
    action = (sigma * rng.standard_normal((n, 3))).astype(np.float32)
    target = -1e4 * np.sum((action - optima[option]) ** 2, axis=1) + 0.01 * rng.standard_normal(n)
    critic = QuadraticCritic(action_dim=3, hidden=(32,))
    variables = fit(critic, jnp.asarray(obs), jnp.asarray(action), jnp.asarray(target))

    def value(a, o):
        return critic.apply(variables, o[None], a[None])[0]

    for k in range(2):
        o = jnp.eye(2)[k]
        grad = jax.grad(value)(jnp.zeros(3), o)
        cosine = grad @ optima[k] / (jnp.linalg.norm(grad) * np.linalg.norm(optima[k]))
        assert cosine > np.cos(np.radians(5.0)), (k, grad)
        hessian = jax.hessian(value)(jnp.zeros(3), o)
        a = -jnp.linalg.solve(hessian, grad)  # the fitted model's maximum
        assert np.linalg.norm(a - optima[k]) < 1e-3, (k, a)


def test_quadratic_critic_ignores_action_dimensions_past_dims():
    critic = QuadraticCritic(action_dim=5, dims=3, hidden=(8,))
    obs, action = jnp.ones((4, 2)), jnp.zeros((4, 5))
    variables = init_critic(jax.random.PRNGKey(1), critic, obs, action)
    moved = action.at[:, 3:].set(7.0)
    np.testing.assert_array_equal(critic.apply(variables, obs, action),
                                  critic.apply(variables, obs, moved))  # fmt: skip


def test_an_unknown_critic_head_is_named():
    with pytest.raises(ValueError, match="unknown critic_head 'cubic'"):
        make_critic(DDPGConfig(critic_head="cubic"), 3)


def test_a_quadratic_meta_critic_trains_on_actors_pre_trained_with_the_mlp_one():
    """``init(keys, actors)``: the actors kept bit for bit, the critics built for the config (a
    quadratic meta-critic's last layer: 1 + n + n(n + 1) / 2 outputs), and a chunk trains."""
    tiny = ["seeds=1", "pretrain_iters=2", "goal_copies=1", "train.num_envs=2",
            "train.iterations=1", "train.sub_updates=2", "train.meta_updates=2"]  # fmt: skip
    demo = viapoint_line(0).position
    keys = jax.random.split(jax.random.PRNGKey(0), 1)
    _, init, _, _ = make_run(apply_overrides(ViaPointConfig(), tiny), demo, hierarchical=True)
    before = init(keys)[0].agent
    cfg = apply_overrides(ViaPointConfig(), [*tiny, "meta.critic_head=quadratic"])
    _, init, chunk, _ = make_run(cfg, demo, hierarchical=True)
    states, report, _ = init(keys, (before.sub.actor, before.meta.actor))
    jax.tree_util.tree_map(np.testing.assert_array_equal, states.agent.meta.actor,
                           before.meta.actor)  # fmt: skip
    n = demo.shape[1]
    last = states.agent.meta.critic["params"]["MLP_0"]["Dense_3"]["kernel"]
    assert last.shape[-1] == 1 + n + n * (n + 1) // 2
    assert np.isnan(report["sub_loss"]).all()
    states, metrics = chunk(states)
    assert all(np.isfinite(leaf).all() for leaf in jax.tree_util.tree_leaves(metrics))
