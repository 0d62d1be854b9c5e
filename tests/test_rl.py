"""Replay buffer, DDPG targets and updates, pre-training regression."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hdmpjax.rl import replay
from hdmpjax.rl.ddpg import DDPG, DDPGConfig, Transition
from hdmpjax.rl.networks import Actor, Critic, init_actor, init_critic
from hdmpjax.rl.regression import fit_actor, fit_actors


def transition(n, obs_dim=2, act_dim=1, reward=0.0, discount=0.99):
    obs = jnp.arange(n * obs_dim, dtype=jnp.float32).reshape(n, obs_dim)
    return Transition(
        actor_obs=obs,
        obs=obs,
        action=jnp.zeros((n, act_dim)),
        reward=jnp.full((n,), reward),
        discount=jnp.full((n,), discount),
        next_actor_obs=obs + 1.0,
        next_obs=obs + 1.0,
    )


def test_buffer_wraps_and_samples_only_filled_slots():
    example = jax.tree_util.tree_map(lambda x: x[0], transition(1))
    buf = replay.init(example, capacity=5)
    buf = replay.add(buf, transition(3, reward=1.0))
    assert int(buf.size) == 3 and int(buf.position) == 3
    batch = replay.sample(buf, jax.random.PRNGKey(0), 200)
    assert np.all(np.asarray(batch.reward) == 1.0)  # never an empty (zero) slot
    buf = replay.add(buf, transition(4, reward=2.0))
    assert int(buf.size) == 5 and int(buf.position) == 2
    # slots 3, 4, 0, 1 were overwritten by the second batch; slot 2 still holds the first
    np.testing.assert_array_equal(np.asarray(buf.data.reward), [2.0, 2.0, 1.0, 2.0, 2.0])


def test_buffer_rejects_batch_larger_than_capacity():
    example = jax.tree_util.tree_map(lambda x: x[0], transition(1))
    with pytest.raises(ValueError, match="does not fit"):
        replay.add(replay.init(example, 2), transition(3))


def test_buffer_rejects_misshaped_batches():
    """Rows without the batch axis, a wrong feature size or a wrong ``valid`` length raise
    instead of being broadcast into the ring."""
    example = jax.tree_util.tree_map(lambda x: x[0], transition(1))
    buf = replay.init(example, capacity=8)
    with pytest.raises(AssertionError):
        replay.add(buf, example)  # one transition without its leading axis
    with pytest.raises(AssertionError):
        replay.add(buf, transition(4)._replace(obs=jnp.zeros((4, 1))))
    with pytest.raises(AssertionError):
        replay.add(buf, transition(4), valid=jnp.ones(3, bool))
    chex.assert_trees_all_equal_shapes(replay.add(buf, transition(4)), buf)


def make_learner(cfg, act_dim=1, dtype=None):
    learner = DDPG(Actor(action_dim=act_dim, dtype=dtype), Critic(hidden=(16,), dtype=dtype), cfg)
    tr = transition(8, act_dim=act_dim)
    unit_actions = jax.random.normal(jax.random.PRNGKey(9), tr.action.shape)  # out_std ~ 1
    actor = init_actor(jax.random.PRNGKey(0), learner.actor, tr.actor_obs, unit_actions)
    keys = jax.random.split(jax.random.PRNGKey(1), cfg.num_critics)
    critic = jax.vmap(lambda k: init_critic(k, learner.critic, tr.obs, tr.action))(keys)
    return learner, learner.init(actor, critic), tr


def test_critic_target_hand_computed_terminal_and_non_terminal():
    """With no target noise and soft_update 0, the critic regresses onto r + d * min Q'."""
    cfg = DDPGConfig(target_noise=0.0, soft_update=0.0, critic_lr=0.0, actor_lr=0.0)
    learner, state, tr = make_learner(cfg)
    batch = tr._replace(reward=jnp.array([1.0, -2.0] * 4), discount=jnp.array([0.9, 0.0] * 4))
    next_q = learner.q_values(
        state.target_critic,
        batch.next_obs,
        learner.actor.apply(state.target_actor, batch.next_actor_obs),
    )
    q = learner.q_values(state.critic, batch.obs, batch.action)
    # y = r + d * min(Q1', Q2'): 1 + 0.9 min(...) for even rows, -2 exactly for the terminal ones
    y = batch.reward + batch.discount * jnp.min(next_q, axis=0)
    np.testing.assert_allclose(np.asarray(y[1::2]), -2.0)
    want = float(jnp.mean(jnp.sum((q - y[None]) ** 2, axis=0)))
    _, metrics = jax.jit(learner.update)(state, batch, jax.random.PRNGKey(0))  # eager: 20 s
    np.testing.assert_allclose(float(metrics["critic_loss"]), want, rtol=1e-5)


@pytest.mark.parametrize("dtype", [None, jnp.bfloat16])
def test_critic_learns_a_constant_reward_bandit(dtype):
    """One-step episodes with reward 1: Q converges to 1 (rejax-style probe), also with the
    layers computing in bfloat16."""
    cfg = DDPGConfig(critic_lr=1e-2, actor_lr=0.0, twin_critics=False)
    learner, state, tr = make_learner(cfg, dtype=dtype)
    batch = tr._replace(reward=jnp.ones(8), discount=jnp.zeros(8))
    step = jax.jit(lambda s, k: learner.update(s, batch, k))
    for k in jax.random.split(jax.random.PRNGKey(3), 300):
        state, metrics = step(state, k)
    chex.assert_tree_all_finite((state, metrics))
    q = learner.q_value(state.critic, batch.obs, batch.action)
    np.testing.assert_allclose(np.asarray(q), 1.0, atol=0.1)


@pytest.mark.parametrize("residual, ensemble", [(False, 0), (True, 0), (False, 3)])
def test_actor_moves_up_the_critic_gradient(residual, ensemble):
    """Reward = action (one-step): after training, the actor's action has increased, also when
    the critic sees the action as its deviation from the pre-trained actor's, and when it ascends
    the mean of an ensemble of three critics."""
    cfg = DDPGConfig(
        critic_lr=1e-2,
        actor_lr=1e-2,
        twin_critics=False,
        residual_critic=residual,
        ensemble=ensemble,
    )
    learner, state, tr = make_learner(cfg)
    assert learner.q_values(state.critic, tr.obs, tr.action).shape[0] == max(ensemble, 1)
    prior = learner.act(state, tr.actor_obs)
    seen = np.asarray(learner.critic_action(state, tr.actor_obs, prior + 0.25))
    want = np.full(seen.shape, 0.25) if residual else np.asarray(prior) + 0.25
    np.testing.assert_allclose(seen, want, atol=1e-6)
    before = float(jnp.mean(learner.act(state, tr.actor_obs)))
    key = jax.random.PRNGKey(4)
    step = jax.jit(learner.update)
    for k in jax.random.split(key, 300):
        action = jax.random.normal(k, (8, 1))
        batch = tr._replace(action=action, reward=action[:, 0], discount=jnp.zeros(8))
        state, _ = step(state, batch, k)
    assert float(jnp.mean(learner.act(state, tr.actor_obs))) > before + 0.5


def _scale_critic(state, c):
    """The same critic with its output (last layer) multiplied by c: Q -> c Q."""
    head = state.critic["params"]["MLP_0"]["Dense_1"]
    scaled = {k: c * v for k, v in head.items()}
    params = {"MLP_0": {**state.critic["params"]["MLP_0"], "Dense_1": scaled}}
    return state.replace(critic={**state.critic, "params": params})


def test_an_ensemble_actor_ascends_the_mean_of_its_critics():
    """Critics Q and -3Q (one network, its copy with the head scaled): the twin learner ascends
    the first (Q), the ensemble their mean (-Q), so with the critics frozen the two actors move
    their action in opposite directions."""
    moves = []
    for ensemble in (0, 2):
        cfg = DDPGConfig(critic_lr=0.0, actor_lr=1e-3, ensemble=ensemble)
        learner, state, tr = make_learner(cfg)
        same = jax.tree.map(lambda v: v.at[1].set(v[0]), state.critic["params"])
        head = same["MLP_0"]["Dense_1"]
        sign = lambda v: jnp.array([1.0, -3.0]).reshape(2, *([1] * (v.ndim - 1)))  # noqa: E731
        head = {k: v * sign(v) for k, v in head.items()}
        params = {"MLP_0": {**same["MLP_0"], "Dense_1": head}}
        state = state.replace(critic={**state.critic, "params": params})
        q = learner.q_values(state.critic, tr.obs, tr.action)
        np.testing.assert_allclose(np.asarray(q[1]), -3 * np.asarray(q[0]), rtol=1e-5, atol=1e-6)
        before = float(jnp.mean(learner.act(state, tr.actor_obs)))
        step = jax.jit(learner.update)
        for k in jax.random.split(jax.random.PRNGKey(6), 20):
            state, _ = step(state, tr, k)
        moves.append(float(jnp.mean(learner.act(state, tr.actor_obs))) - before)
    assert moves[0] * moves[1] < 0 and min(abs(m) for m in moves) > 1e-3, moves


def _mean_actions(cfg: DDPGConfig, updates: int, seed: int) -> list[float]:
    """The mean action of ``make_learner(cfg)``'s actor before and after each of ``updates``
    updates on its one batch."""
    learner, state, tr = make_learner(cfg)
    step = jax.jit(learner.update)
    actions = [float(jnp.mean(learner.act(state, tr.actor_obs)))]
    for k in jax.random.split(jax.random.PRNGKey(seed), updates):
        state, _ = step(state, tr, k)
        actions.append(float(jnp.mean(learner.act(state, tr.actor_obs))))
    return actions


def test_actor_decay_shrinks_the_actors_steps_to_a_tenth():
    """Frozen critic, so every actor gradient points the same way: past the decay's end
    (``actor_decay_steps=30``) the actor's last 10 of 40 updates move its action about a tenth as
    far as at a constant rate, while its first 5 move it about as far."""
    moves = []
    for decay in (0, 30):
        cfg = DDPGConfig(critic_lr=0.0, actor_lr=1e-3, actor_decay_steps=decay)
        actions = _mean_actions(cfg, 40, seed=7)
        moves.append((actions[5] - actions[0], actions[40] - actions[30]))
    (early_constant, late_constant), (early_decay, late_decay) = moves
    assert 0.8 < early_decay / early_constant < 1.05, moves
    assert 0.03 < late_decay / late_constant < 0.2, moves


@pytest.mark.parametrize("normalize_q", [True, False])
def test_normalized_q_makes_the_actor_step_independent_of_the_return_scale(normalize_q):
    """TD3+BC's lambda = 1 / mean|Q|: scaling Q by 1000 leaves the proximal balance alone."""
    cfg = DDPGConfig(critic_lr=0.0, actor_lr=1e-2, prior_weight=1.0, normalize_q=normalize_q)
    learner, state, tr = make_learner(cfg)
    step = jax.jit(learner.update)
    finals = []
    for scale in (1.0, 1000.0):
        s = _scale_critic(state, scale)
        for k in jax.random.split(jax.random.PRNGKey(5), 30):
            s, _ = step(s, tr, k)
        finals.append(np.asarray(learner.act(s, tr.actor_obs)))
    gap = np.max(np.abs(finals[0] - finals[1]))
    if normalize_q:
        assert gap < 1e-4
    else:  # plain DPG: the 1000x larger critic drowns the proximal term
        assert gap > 1e-2


def test_bounded_actions_stay_inside():
    learner, state, tr = make_learner(DDPGConfig())
    bounded = learner._replace(low=jnp.array([-0.01]), high=jnp.array([0.01]))
    action = bounded.act(state, 100.0 * tr.actor_obs)
    assert float(jnp.max(jnp.abs(action))) <= 0.01


def test_pretraining_fits_targets_unclipped():
    """Targets far outside [-1, 1] are reached: the output is affine, never squashed."""
    x = jnp.linspace(0.0, 1.0, 50)[:, None]
    y = jnp.concatenate([300.0 * jnp.sin(3 * x), -50.0 + 10 * x], axis=1)
    variables, losses = fit_actor(jax.random.PRNGKey(0), Actor(action_dim=2), x, y, 3000, 1e-3)
    pred = Actor(action_dim=2).apply(variables, x)
    assert float(losses[-1]) < 1e-2 * float(losses[0])
    assert float(jnp.max(pred[:, 0])) > 250.0


def test_standardized_pretraining_fits_the_small_output_too():
    """One output 100x the other's scale (a gripper's forcing beside a position's): the raw
    squared error (the paper's loss) leaves the small one a relative error the standardized
    loss (``pretrain_standardized``) cuts at least 3x, at the same Adam steps."""
    x = jnp.linspace(0.0, 1.0, 400)[:, None]
    y = jnp.concatenate([300.0 * jnp.tanh(20 * (x - 0.5)), 2.0 * jnp.sin(12 * x)], axis=1)
    relative = {}
    for standardized in (False, True):
        variables, _ = fit_actor(
            jax.random.PRNGKey(0), Actor(action_dim=2), x, y, 3000, 1e-3, 1e-3, 1e-5, standardized
        )
        err = Actor(action_dim=2).apply(variables, x) - y
        relative[standardized] = float(jnp.sqrt(jnp.mean(err[:, 1] ** 2)) / jnp.std(y[:, 1]))
    assert relative[True] < relative[False] / 3, relative


def test_actors_fitted_in_one_loop_are_those_fitted_alone():
    """Pre-training's sub- and meta-actor share one ``lax.scan`` (``fit_actors``): each ends
    where it ends fitted alone, parameters and loss curve, under the cosine schedule and the
    standardized loss, although their inputs, outputs and scales differ."""
    x1 = jax.random.normal(jax.random.PRNGKey(0), (300, 4))
    y1 = jnp.sin(x1[:, :3]) * jnp.array([[1.0, 10.0, 60.0]])
    x2 = jax.random.normal(jax.random.PRNGKey(1), (40, 6))
    y2 = jnp.cos(x2[:, :2])
    problems = [
        (jax.random.PRNGKey(2), Actor(action_dim=3), x1, y1),
        (jax.random.PRNGKey(3), Actor(action_dim=2), x2, y2),
    ]
    rates = {"learning_rate": 3e-3, "final_learning_rate": 1e-6, "standardized": True}
    together = fit_actors(problems, 500, **rates)
    for problem, (variables, losses) in zip(problems, together, strict=True):
        alone, alone_losses = fit_actor(*problem, 500, **rates)
        np.testing.assert_allclose(losses, alone_losses, rtol=1e-6)
        for a, b in zip(jax.tree.leaves(variables), jax.tree.leaves(alone), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7)
        assert float(losses[-1]) < 0.1 * float(losses[0])


def test_pretraining_step_size_is_checked_before_anything_runs():
    from hdmpjax import registry
    from hdmpjax.overrides import ConfigError

    for bad in ("pretrain_lr_end=1.0", "pretrain_lr_end=0", "pretrain_lr=-1e-3"):
        with pytest.raises(ConfigError, match="pretrain_lr"):
            registry.load("pickplace", [bad])


def test_return_to_go_discounts_the_later_options():
    from hdmpjax.rl.hierarchical import return_to_go

    r = jnp.asarray([1.0, 2.0, -4.0])
    g = np.asarray(return_to_go(r, 0.5))
    np.testing.assert_allclose(g, [1.0 + 0.5 * (2.0 + 0.5 * -4.0), 2.0 + 0.5 * -4.0, -4.0])


def test_option_prior_scale_gives_each_options_meta_observation_its_factor():
    """The meta actor sees the phase at each option's start; ``hierarchy.option_prior`` turns it
    into that option's factor of the proximal weight (a wrong count is named by ``build``:
    ``tests/test_exploration.py``)."""
    import dataclasses

    import jax.numpy as jnp

    from hdmpjax.rl.hierarchy_config import HierarchyConfig, option_prior_scale

    hcfg = HierarchyConfig(segment_ends=(100, 250, 400), option_prior=(20.0, 1.0, 5.0))
    alpha = 4.6
    scale = option_prior_scale(hcfg, alpha)
    phases = jnp.exp(-alpha * jnp.array([0.0, 100.0, 250.0]) / 400.0)[:, None]
    np.testing.assert_array_equal(np.asarray(scale(phases)), [20.0, 1.0, 5.0])
    assert option_prior_scale(dataclasses.replace(hcfg, option_prior=()), alpha) is None


def test_meta_phase_basis_gives_each_option_start_its_own_bump():
    """``hierarchy.meta_phase_basis``: at each option's start phase its own bump is 1 and every
    other under 0.02 (the inputs are near-disjoint), and the per-option prior factors still find
    their option from it."""
    import dataclasses

    from hdmpjax.rl.hierarchy_config import HierarchyConfig, meta_actor_input, option_prior_scale

    hcfg = HierarchyConfig(
        segment_ends=(450, 600, 925, 1125, 1350), option_prior=(20.0, 1.0, 5.0, 2.0, 3.0)
    )
    alpha = 4.6
    phases = jnp.exp(-alpha * jnp.array([0.0, 450.0, 600.0, 925.0, 1125.0]) / 1350.0)[:, None]
    basis = dataclasses.replace(hcfg, meta_phase_basis=True)
    bumps = np.asarray(meta_actor_input(basis, alpha, phases))
    assert bumps.shape == (5, 5)
    np.testing.assert_allclose(np.diag(bumps), 1.0, rtol=1e-6)
    assert np.max(bumps - np.diag(np.diag(bumps))) < 0.02
    np.testing.assert_array_equal(np.asarray(meta_actor_input(hcfg, alpha, phases)), phases)
    scale = option_prior_scale(basis, alpha)
    np.testing.assert_array_equal(np.asarray(scale(jnp.asarray(bumps))), hcfg.option_prior)


def test_trust_region_holds_each_step_near_the_recent_actors_not_the_pretrained_one():
    """Frozen critic, so every actor gradient points the same way. ``trust_weight`` pulls the
    actor towards the target actor: with the target held (``soft_update=0``) the actor stops a
    bounded distance away (the last 20 of 60 updates move it under a tenth as far as the first
    20); with the target following (``soft_update=0.2``) it keeps travelling, unlike under the
    pre-trained prior."""
    travel = {}
    for rho in (0.0, 0.2):
        cfg = DDPGConfig(
            critic_lr=0.0, actor_lr=1e-3, trust_weight=1.0, soft_update=rho, normalize_q=True
        )
        actions = _mean_actions(cfg, 60, seed=8)
        travel[rho] = (abs(actions[20] - actions[0]), abs(actions[60] - actions[40]))
    held, following = travel[0.0], travel[0.2]
    assert held[1] < 0.1 * held[0], travel
    assert following[1] > 0.3 * following[0] and following[1] > 5 * held[1], travel


def test_prior_axes_hold_one_action_dimension_harder():
    """A fresh critic under a constant reward (frozen) pulls a 2-D actor some way; with the
    proximal term 100x on the second dimension (``prior_axes=(1, 100)``) that dimension settles
    under a fifth as far from the pre-trained action as without, the first where it was."""
    moves = []
    for axes in ((), (1.0, 100.0)):
        cfg = DDPGConfig(critic_lr=0.0, actor_lr=1e-2, prior_weight=0.3, prior_axes=axes)
        learner, state, tr = make_learner(cfg, act_dim=2)
        start = np.asarray(learner.act(state, tr.actor_obs))
        step = jax.jit(learner.update)
        for k in jax.random.split(jax.random.PRNGKey(9), 200):
            state, _ = step(state, tr, k)
        moves.append(np.abs(np.asarray(learner.act(state, tr.actor_obs)) - start).mean(axis=0))
    free, held = moves
    assert free[1] > 0.05, moves
    assert held[1] < 0.2 * free[1], moves
    np.testing.assert_allclose(held[0], free[0], rtol=0.3)


def test_a_per_dimension_prior_scale_acts_as_prior_axes():
    """``DDPG.prior_scale`` may give each sample a factor per action dimension (the meta
    learner's per-option, per-axis ``hierarchy.option_prior``): factors (1, 100) for every
    sample move the actor as ``prior_axes=(1, 100)`` does."""
    import dataclasses

    def moved(cfg, scale=None):
        learner, state, tr = make_learner(cfg, act_dim=2)
        learner = learner._replace(prior_scale=scale)
        start = np.asarray(learner.act(state, tr.actor_obs))
        step = jax.jit(learner.update)
        for k in jax.random.split(jax.random.PRNGKey(9), 100):
            state, _ = step(state, tr, k)
        return np.asarray(learner.act(state, tr.actor_obs)) - start

    cfg = DDPGConfig(critic_lr=0.0, actor_lr=1e-2, prior_weight=0.3)
    axes = moved(dataclasses.replace(cfg, prior_axes=(1.0, 100.0)))
    per_dim = moved(cfg, lambda obs: jnp.broadcast_to(jnp.asarray([1.0, 100.0]), (len(obs), 2)))
    assert np.abs(moved(cfg)[:, 1]).mean() > 5 * np.abs(axes[:, 1]).mean()
    np.testing.assert_allclose(per_dim, axes, rtol=1e-4, atol=1e-6)


def test_option_axis_table_broadcasts_numbers_and_pads_tuples():
    from hdmpjax.rl.hierarchy_config import option_axis_table

    table = option_axis_table((5.0, (0.1, 0.2), 3), 3)
    np.testing.assert_allclose(table, [[5, 5, 5], [0.1, 0.2, 1], [3, 3, 3]], rtol=1e-7)
    with pytest.raises(ValueError, match="option 1 has 4 per-axis factors for a 3-D goal"):
        option_axis_table((1.0, (1, 1, 1, 1)), 3)


def test_bfloat16_networks_keep_float32_parameters_and_outputs_and_their_function():
    obs = jax.random.normal(jax.random.PRNGKey(0), (64, 4))
    actions = jax.random.normal(jax.random.PRNGKey(1), (64, 2))
    full, half = Critic(), Critic(dtype=jnp.bfloat16)
    variables = init_critic(jax.random.PRNGKey(2), full, obs, actions)
    chex.assert_trees_all_equal_shapes_and_dtypes(
        variables, init_critic(jax.random.PRNGKey(2), half, obs, actions)
    )
    q_full, q_half = full.apply(variables, obs, actions), half.apply(variables, obs, actions)
    assert q_half.dtype == jnp.float32
    # bfloat16 keeps 8 bits of mantissa: the same function to ~1 % of its scale, not exactly
    scale = float(jnp.abs(q_full).max())
    assert 0 < float(jnp.abs(q_half - q_full).max()) < 0.02 * scale
    actor = Actor(action_dim=2, dtype=jnp.bfloat16)
    a = actor.apply(init_actor(jax.random.PRNGKey(3), actor, obs, actions), obs)
    assert a.dtype == jnp.float32 and a.shape == (64, 2)


def test_a_hierarchical_chunk_trains_with_bfloat16_networks_and_an_unknown_dtype_is_named():
    from hdmpjax.demo.generators import viapoint_line
    from hdmpjax.overrides import apply_overrides
    from hdmpjax.training.builder import make_run
    from hdmpjax.training.viapoint import ViaPointConfig

    tiny = ["seeds=1", "pretrain_iters=2", "goal_copies=1", "train.num_envs=2",
            "train.iterations=1", "train.sub_updates=2", "train.meta_updates=2"]  # fmt: skip
    demo = viapoint_line(0).position
    half = [*tiny, "sub.network_dtype=bfloat16", "meta.network_dtype=bfloat16"]
    _, init, chunk, _ = make_run(apply_overrides(ViaPointConfig(), half), demo, True)
    states, _, _ = init(jax.random.split(jax.random.PRNGKey(0), 1))
    states, metrics = chunk(states)
    assert all(np.isfinite(leaf).all() for leaf in jax.tree_util.tree_leaves(metrics))
    kernel = states.agent.sub.critic["params"]["MLP_0"]["Dense_0"]["kernel"]
    assert kernel.dtype == jnp.float32
    with pytest.raises(ValueError, match="unknown network_dtype 'float16'; choose from"):
        make_run(
            apply_overrides(ViaPointConfig(), [*tiny, "sub.network_dtype=float16"]), demo, True
        )
