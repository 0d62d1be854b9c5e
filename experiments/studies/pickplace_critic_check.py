"""Does the meta-critic see eq. 7's path pull?

``python experiments/studies/pickplace_critic_check.py RUN``.

The meta-actor follows the meta-critic's action gradient ``dQ(s_k, g)/dg`` (deterministic policy
gradient, Silver et al. 2014). For a trained ``pickplace`` run without physics (``--set
physics=False``: the DMP's output is the pose, so an episode is a deterministic function of the
goals) this compares, at every option ``k`` and goal coordinate ``i`` that the meta-controller
picks, that gradient with the true one: the central difference of the greedy episode's discounted
return-to-go

    G_k(g) = sum_{j >= k} gamma^(j - k) R_j,   dG_k/dg_ki ~ (G_k(g + h e_ki) - G_k(g - h e_ki)) / 2h

where every other goal stays the greedy policy's and the sub-actor acts greedily (``replay_error``:
the greedy goals given back give the greedy return-to-go). The true
gradient is also split by eq. 7's terms (the control term is the path's pull). Also reported:
the critic's value error ``Q(s_k, g_k) - G_k``. Writes ``RUN/critic_check.json``.

``--lines`` also prints, for seed 0, ``G_k`` and ``Q`` along each axis of each option's goal
(offsets ``LINE_OFFSETS`` from the greedy goal, every other goal greedy), relative to their values
at the greedy goal: the shape of what the critic learned, not only its slope (a dip of ~3
return exactly at the greedy goal was found this way; docs/BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

OPTIONS = ("grasp", "lifted", "before shelf", "release", "destination")
LINE_OFFSETS = (-0.06, -0.03, -0.02, -0.01, -0.005, 0.0, 0.005, 0.01, 0.02, 0.03, 0.06)


def forced_goals(agent):
    """``episode(state, reward_fn, x0, goals)``: the greedy episode with the option goals given."""
    forced = agent._replace(config=dataclasses.replace(agent.config, meta_dims=0))

    def episode(state, reward_fn, x0, goals):
        key = jax.random.PRNGKey(0)  # unused without exploration or a plant
        return forced._replace(option_goals=goals).episode(state, reward_fn, x0, key, 0.0)

    return episode


def option_returns_to_go(rewards: jnp.ndarray, gamma: float) -> jnp.ndarray:
    """(K,) ``G_k = sum_{j >= k} gamma^(j - k) R_j`` of (K,) option returns."""
    return jax.lax.scan(lambda g, r: (r + gamma * g, r + gamma * g), 0.0, rewards, reverse=True)[1]


def meta_returns_to_go(agent, meta_rewards: jnp.ndarray) -> jnp.ndarray:
    """(K,) ``G_k`` of an episode's (K,) meta rewards: with Monte-Carlo option returns they
    already are ``G_k``, else the option returns are discounted back."""
    if agent.config.meta_monte_carlo:
        return meta_rewards
    return option_returns_to_go(meta_rewards, agent.meta.config.gamma)


def critic_value(agent, state):
    """``q(goal, obs, actor_obs)``: the meta-critic's value of ``goal`` as the actor ascends it."""

    def q(g, o, actor_o):
        return agent.meta.q_value(
            state.meta.critic, o, agent.meta.critic_action(state.meta, actor_o, g)
        )

    return q


def check_seed(agent, reward_fn, x0, state, step: float) -> dict:
    """Critic and true goal gradients of one seed's greedy policy (see the module docstring)."""
    episode = forced_goals(agent)
    greedy = agent.episode(state, reward_fn, x0, jax.random.PRNGKey(0), 0.0)
    goals, obs = greedy.goals, greedy.meta.obs
    dims = agent.config.meta_dims if agent.config.meta_dims >= 0 else goals.shape[1]
    num_options, dim = goals.shape
    basis = jnp.eye(num_options * dim).reshape(num_options, dim, num_options, dim)[:, :dims]
    moved = jnp.concatenate(
        [goals[None, None] + step * basis, goals[None, None] - step * basis]
    ).reshape(-1, *goals.shape)
    runs = jax.vmap(lambda g: episode(state, reward_fn, x0, g))(moved)
    to_go = jax.vmap(lambda r: meta_returns_to_go(agent, r))(runs.meta.reward)
    to_go = to_go.reshape(2, num_options, dims, num_options)
    k = np.arange(num_options)
    true_grad = (to_go[0, k, :, k] - to_go[1, k, :, k]) / (2 * step)  # (K, dims)
    split = {name: v.reshape(2, num_options, dims) for name, v in runs.reward_terms.items()}
    terms = {name: (v[0] - v[1]) / (2 * step) for name, v in split.items()}
    q = critic_value(agent, state)
    actor_obs = greedy.meta.actor_obs
    critic_grad = jax.vmap(jax.grad(q))(goals, obs, actor_obs)[:, :dims]
    value = jax.vmap(q)(goals, obs, actor_obs)
    actual = meta_returns_to_go(agent, greedy.meta.reward)
    replayed = meta_returns_to_go(agent, episode(state, reward_fn, x0, goals).meta.reward)
    return {
        "true_grad": true_grad,
        "critic_grad": critic_grad,
        "term_grad": terms,
        "q": value,
        "return_to_go": actual,
        "replay_error": jnp.max(jnp.abs(replayed - actual)),
        "goals": goals[:, :dims],
    }


def lines_seed(agent, reward_fn, x0, state) -> tuple[np.ndarray, np.ndarray]:
    """(K, dims, len(LINE_OFFSETS)) ``G_k`` and ``Q`` with option k's goal moved along one axis,
    each minus its value at the greedy goal."""
    episode = forced_goals(agent)
    greedy = agent.episode(state, reward_fn, x0, jax.random.PRNGKey(0), 0.0)
    goals = greedy.goals
    dims = agent.config.meta_dims if agent.config.meta_dims >= 0 else goals.shape[1]
    offsets = jnp.asarray(LINE_OFFSETS)
    grid = jnp.eye(goals.size).reshape(*goals.shape, *goals.shape)[:, :dims]  # (K, dims, K, D)
    # moved: (H, K, dims, K, D), option k's goal moved along axis d by each offset
    moved = goals[None, None, None] + offsets[:, None, None, None, None] * grid[None]
    flat = moved.reshape(-1, *goals.shape)
    to_go = jax.vmap(
        lambda g: meta_returns_to_go(agent, episode(state, reward_fn, x0, g).meta.reward)
    )(flat)
    num_options = goals.shape[0]
    to_go = to_go.reshape(len(LINE_OFFSETS), num_options, dims, num_options)
    k = np.arange(num_options)
    g_line = jnp.swapaxes(to_go[:, k, :, k], 1, 2)  # (K, H, dims) -> (K, dims, H)
    q = critic_value(agent, state)
    own = moved[:, k, :, k]  # (K, H, dims, D): option k's own moved goal
    along = jax.vmap(jax.vmap(q, (0, None, None)), (0, None, None))  # over H, then dims
    q_line = jax.vmap(along)(own, greedy.meta.obs, greedy.meta.actor_obs)
    q_line = jnp.swapaxes(q_line, 1, 2)
    centre = LINE_OFFSETS.index(0.0)
    return g_line - g_line[..., centre : centre + 1], q_line - q_line[..., centre : centre + 1]


def restored(run: Path, cfg, which: str = "latest"):
    """(agent, eq. 7's ``reward_fn``, start pose, per-seed agent states) of the pickplace run
    ``run`` trained with ``cfg`` (its ``latest`` or ``best`` checkpoint)."""
    from hdmpjax.training.pickplace import demonstration, make_pickplace, restore_run

    if cfg.physics:
        raise ValueError(
            "the check needs a run trained with physics=False (deterministic episodes)"
        )
    demo = demonstration(cfg)
    agent = make_pickplace(cfg, demo)[0]
    _, _, states = restore_run(run, cfg, which)
    points = cfg.task.points(demo)
    reward_fn = lambda t, x, xd, info: cfg.task.reward_terms(points, t, x, xd, info)  # noqa: E731
    return agent, reward_fn, jnp.asarray(demo[0], jnp.float32), states.agent


def lines_run(run: Path, cfg) -> tuple[np.ndarray, np.ndarray]:
    """``lines_seed`` of seed 0 of the pickplace run ``run`` (trained with ``cfg``)."""
    agent, reward_fn, x0, states = restored(run, cfg)
    state = jax.tree_util.tree_map(lambda a: a[0], states)
    lines = jax.jit(lambda s: lines_seed(agent, reward_fn, x0, s))(state)
    return tuple(np.asarray(a) for a in jax.device_get(lines))


def print_lines(run: Path, cfg) -> None:
    """``lines_run``, printed per option and axis."""
    g_line, q_line = lines_run(run, cfg)
    print("offsets [cm]:", " ".join(f"{100 * h:+g}" for h in LINE_OFFSETS))
    for k in range(g_line.shape[0]):
        for d in range(g_line.shape[1]):
            name = OPTIONS[k] if g_line.shape[0] == len(OPTIONS) else f"option {k}"
            print(f"  {name:13s} {'xyz'[d] if d < 3 else d}: G", np.round(g_line[k, d], 2))
            print(f"  {'':13s}    Q", np.round(q_line[k, d], 2))


def check_run(run: Path, cfg, step: float = 0.005, which: str = "latest") -> dict:
    """Per seed of the pickplace run ``run`` (trained with ``cfg``): ``check_seed``'s arrays."""
    agent, reward_fn, x0, states = restored(run, cfg, which)
    check = lambda s: check_seed(agent, reward_fn, x0, s, step)  # noqa: E731
    checked = jax.device_get(jax.jit(jax.vmap(check))(states))  # leaves (seeds, ...)
    rows = [jax.tree_util.tree_map(lambda a, i=i: np.asarray(a[i]).tolist(), checked)
            for i in range(cfg.seeds)]  # fmt: skip
    report = {"step_m": step, "checkpoint": which, "seeds": rows}
    (run / "critic_check.json").write_text(json.dumps(report, indent=1))
    return report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a pickplace run trained with physics=False")
    parser.add_argument("--step", type=float, default=0.005, help="finite-difference step [m]")
    parser.add_argument("--checkpoint", choices=("latest", "best"), default="latest")
    parser.add_argument("--lines", action="store_true", help="also print G and Q along each axis")
    args = parser.parse_args(argv)
    from hdmpjax.commands.runs import RunError, load_run

    try:
        experiment, cfg, _, _ = load_run(args.run)
    except RunError as err:
        sys.exit(f"error: {err}")
    if not experiment.evaluate.endswith(":evaluate_hrl"):
        sys.exit(f"error: {experiment.name!r} is not an HRL pick-and-place experiment")
    try:
        report = check_run(args.run, cfg, args.step, args.checkpoint)
    except ValueError as err:
        sys.exit(f"error: {err}")
    for seed, row in enumerate(report["seeds"]):
        true, critic = np.array(row["true_grad"]), np.array(row["critic_grad"])
        control = np.array(row["term_grad"]["control"])
        print(
            f"seed {seed}: |grad| of G_k over the picked goal [return per m] (replay error "
            f"{row['replay_error']:.1e})"
        )
        names = OPTIONS if len(true) == len(OPTIONS) else [f"option {k}" for k in range(len(true))]
        for k, name in enumerate(names):
            print(
                f"  {name:13s} true {np.linalg.norm(true[k]):8.4f}  control term "
                f"{np.linalg.norm(control[k]):8.4f}  critic {np.linalg.norm(critic[k]):8.4f}  "
                f"|critic - true| {np.linalg.norm(critic[k] - true[k]):8.4f}  "
                f"Q - G {row['q'][k] - row['return_to_go'][k]:+.4f}"
            )
    print(f"wrote {args.run / 'critic_check.json'}")
    if args.lines:
        print_lines(args.run, cfg)


if __name__ == "__main__":
    main()
