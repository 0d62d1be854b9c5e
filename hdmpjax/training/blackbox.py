"""Black-box baselines of the pick-and-place experiment (paper V-C): PI^BB and CMA-ES.

They search what the HRL's two controllers act on, the options' goal positions and their
forcing terms' RBF weights (``rl.rbf_options``), from the demo's fit, with the same MJX env,
reward (eq. 7), episode budget (``train.num_envs`` episodes per iteration, ``train.iterations``
iterations, ``cfg.seeds`` seeds vmapped) and evaluation
(``training.pickplace_eval.evaluate_policy`` on the same keys) as ``pickplace``. Each iteration
runs the population and one greedy lane (the mean, no noise) in one vmapped batch, then the
update (``rl.blackbox``); the greedy lane's metrics are those of the mean the iteration starts
from.

Measured without physics (CPU, eq. 7 in cm, 2 seeds, docs/BASELINES_CPU.md): with one 1 cm goal
std, weight std 0.1 and the 'unscaled' DMP (512 episodes x 30 iterations) theta0's greedy return
-27.46 became -28.77 (PI^BB) and -31.04 (CMA-ES): the demo's fit (0.26 mm off the demo) sits at
the tips of the cones of eq. 7's point terms (|x - x_grasp| etc., 10 return per cm). The
defaults (the 'rotated' DMP, goal stds 2 mm at the grasp / release / destination and 3 cm at the
two via-points, weight std 0.02, PI^BB's h 10, CMA-ES's sigma0 0.5, 128 episodes x 30
iterations) cut the corners: PI^BB -27.46 -> -21.2..-22.3 (5 seeds, path 1.304 -> 1.154 m),
CMA-ES -> -20.1..-20.8 (1.107 m), grasp and release within 0.3 mm. Under MJX (CPU, 1 episode,
seed 0's mean) both placed the object: -22.77 (PI^BB), -20.84 (CMA-ES), theta0 -28.43 (tracked
to 0.45 mm). h 50 with 5 cm via-point stds reached -16.6 without physics but failed under MJX.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array

from hdmpjax.envs.ur3_pickplace import UR3PickPlace
from hdmpjax.geometry import path_length
from hdmpjax.overrides import ConfigError
from hdmpjax.rl import rbf_options
from hdmpjax.rl.blackbox import make_optimizer
from hdmpjax.tasks.ur3_plant import UR3PosePlant
from hdmpjax.training import devices, rundir
from hdmpjax.training.blackbox_config import PickPlaceBlackBoxConfig
from hdmpjax.training.logging import CSVLog
from hdmpjax.training.pickplace_config import demonstration, env_config
from hdmpjax.training.pickplace_eval import evaluate_policy, replay_learned
from hdmpjax.training.runner import environment, prepare_run_dir, train_chunks


@struct.dataclass
class SearchState:
    opt: Any
    key: Array
    iteration: Array


class BlackBoxRun(NamedTuple):
    """What ``make_blackbox`` builds (see there)."""

    opts: Any
    optimizer: Any
    init: Callable
    chunk: Callable
    evaluate: Callable
    metrics_fn: Callable


def make_blackbox(cfg: PickPlaceBlackBoxConfig, demo: np.ndarray) -> BlackBoxRun:
    """``(opts, optimizer, init, chunk, evaluate, metrics_fn)``: ``init(keys)`` and
    ``chunk(states)`` over seeds as ``runner.train_chunks`` wants them, ``evaluate(z, keys)``
    runs the parameters ``z`` (seeds, P) greedily on keys (seeds, n, 2)."""
    bb = cfg.blackbox
    if bb.goal_std_per_option and len(bb.goal_std_per_option) != len(cfg.task.segment_ends):
        raise ConfigError(
            f"blackbox.goal_std_per_option needs one std per option "
            f"({len(cfg.task.segment_ends)}), got {bb.goal_std_per_option}"
        )
    opts = rbf_options.fit_options(
        cfg.dmp.system(), demo, cfg.task.dt, cfg.task.segment_ends, cfg.dmp.min_amplitude,
        bb.num_basis, bb.goal_std_per_option or bb.goal_std, bb.weight_std,
    )  # fmt: skip
    plant = UR3PosePlant(UR3PickPlace(env_config(cfg))) if cfg.physics else None
    points = cfg.task.points(demo)
    unmeasured = {"on_shelf": jnp.nan, "finger_closure": jnp.zeros(()), "nonfinite": False}
    x0 = jnp.asarray(demo[0], jnp.float32)
    n = cfg.train.num_envs
    opt = make_optimizer(bb.method, n, opts.theta0.shape[0], bb.eliteness, bb.decay, bb.sigma0)

    def reward_fn(t, x, xd, info):
        return cfg.task.reward_terms(points, t, x, xd, info)

    def metrics_fn(episode):
        info = episode.final_info if cfg.physics else unmeasured
        outcome = cfg.task.outcome(points, episode.positions, info)
        in_metres = getattr(cfg.task, "eq7_in_metres", None)  # as training.pickplace reports
        if in_metres is not None:
            outcome["return_m"] = in_metres(episode.reward_terms)
        return outcome

    def rollout(z: Array, key: Array):
        theta = opts.theta0 + opts.scale * z
        return rbf_options.episode(opts, theta, x0, key, reward_fn, plant)

    mesh = devices.episode_mesh(cfg.train.devices, n)  # the candidates over the devices
    run_lanes = devices.lanes(lambda _, z, keys: jax.vmap(rollout)(z, keys), mesh)

    def init_one(key: Array):
        key, key_opt = jax.random.split(key)
        state = SearchState(opt=opt.init(key_opt), key=key, iteration=jnp.zeros((), jnp.int32))
        return state, {}, jnp.zeros(())

    def iteration(st: SearchState, _):
        key, key_ask, key_roll, key_eval = jax.random.split(st.key, 4)
        z, opt_state = opt.ask(key_ask, st.opt)
        batch, greedy = run_lanes(
            None, (z, jax.random.split(key_roll, n)), (opt.mean(opt_state), key_eval)
        )
        returns = jnp.concatenate([batch.extrinsic.sum(-1), greedy.extrinsic.sum(-1)[None]])
        opt_state = opt.tell(z, returns[:-1], opt_state)
        finite = jnp.isfinite(returns[:-1]) & jnp.all(
            jnp.isfinite(batch.positions.reshape(n, -1)), axis=1
        )
        explored = jax.vmap(metrics_fn)(batch)
        explored = jax.tree_util.tree_map(lambda v: jnp.where(finite, v, jnp.nan), explored)
        metrics = {
            "nonfinite_episodes": jnp.sum(~finite).astype(jnp.float32),
            "explore_return": jnp.nanmean(jnp.where(finite, returns[:-1], jnp.nan)),
            "eval_return": returns[-1],
            "sigma": opt.sigma(opt_state),
            **metrics_fn(greedy),
            **{f"explore_{k}": jnp.nanmean(v) for k, v in explored.items()},
            **{f"r_{k}": v for k, v in greedy.reward_terms.items()},
        }
        return SearchState(opt=opt_state, key=key, iteration=st.iteration + 1), metrics

    per_chunk = cfg.train.chunk_iterations
    init = jax.jit(jax.vmap(init_one))
    chunk = jax.jit(
        jax.vmap(lambda s: jax.lax.scan(iteration, s, length=per_chunk)),
        donate_argnums=0,
        **devices.jit_on_mesh(mesh),
    )
    evaluate = jax.jit(jax.vmap(jax.vmap(rollout, in_axes=(None, 0))))
    return BlackBoxRun(opts, opt, init, chunk, evaluate, metrics_fn)


class TimedLog:
    """``CSVLog`` that adds ``train_wall_s`` (seconds since ``start`` at the end of each
    iteration, spread evenly over a chunk's iterations) to every row."""

    def __init__(self, log: CSVLog, start: float):
        self.log, self.start, self.last = log, start, start

    def write(self, agent: str, first_iteration: int, metrics: dict) -> None:
        seeds, its = np.shape(metrics["eval_return"])
        now = time.time()
        wall = self.last - self.start + (now - self.last) * np.arange(1, its + 1) / its
        self.last = now
        self.log.write(
            agent, first_iteration, {**metrics, "train_wall_s": np.tile(wall, (seeds, 1))}
        )

    def __getattr__(self, name):
        return getattr(self.log, name)


def run_blackbox(cfg: PickPlaceBlackBoxConfig, out: Path, resume: bool = False, demo=None) -> dict:
    """Searches from the demo's fit (``demo`` or the generated one), evaluates the final mean
    and theta0 on the HRL's evaluation episodes (without physics and with ``replay_check``, the
    mean's reference also in the C MuJoCo replay, as ``pickplace`` does); writes
    ``metrics.csv``, ``summary.json`` and ``trajectories.npz`` into ``out``. A resumed search
    continues from its last checkpoint (its ``train_wall_s`` then counts from the resume)."""
    prepare_run_dir(cfg, out, resume)
    demo = demonstration(cfg) if demo is None else np.asarray(demo)
    name = cfg.blackbox.method
    start = time.time()
    opts, opt, init, chunk, evaluate, metrics_fn = make_blackbox(cfg, demo)
    log = TimedLog(CSVLog(out / "metrics.csv"), start)
    shown = ("success", "path_ratio", "eval_return", "explore_return", "sigma")
    states, _, _ = train_chunks(cfg, out, name, init, chunk, log, resume, shown)
    train_s = time.time() - start
    done = int(np.asarray(jax.device_get(states.iteration)).reshape(-1)[0])
    z = jax.vmap(opt.mean)(states.opt)
    returns = []

    def evaluated(zs, keys):  # evaluate, keeping each seed's mean return
        episodes = evaluate(zs, keys)
        returns.append(np.asarray(jnp.sum(episodes.extrinsic, -1)).mean(axis=1).tolist())
        return episodes

    report, first = evaluate_policy(cfg, evaluated, metrics_fn, z, cfg.seed + 10_000)
    before, first0 = evaluate_policy(
        cfg, evaluated, metrics_fn, jnp.zeros_like(z), cfg.seed + 10_000
    )
    report["return_per_seed"], before["return_per_seed"] = returns
    goals0, _ = opts.unpack(opts.theta0)
    goals = jax.vmap(lambda zz: opts.unpack(opts.theta0 + opts.scale * zz)[0])(z)
    moved = np.linalg.norm((np.asarray(goals) - np.asarray(goals0)[None])[..., :3], axis=-1)
    reproduction = np.linalg.norm(first0["learned_reference"][0, :, :3] - demo[:, :3], axis=-1)
    episodes = done * cfg.train.num_envs
    summary = {
        "environment": environment(),
        "case": cfg.case,
        "method": name,
        **report,
        **{f"initial_{k}": v for k, v in before.items()},
        "demo_path_length_m": path_length(demo[:, :3]),
        "theta0_reference_error_max_m": float(reproduction.max()),
        "goal_shift_m": moved.tolist(),
        "final_sigma": np.asarray(jax.device_get(jax.vmap(opt.sigma)(states.opt))).tolist(),
        "num_parameters": int(opts.theta0.shape[0]),
        "num_envs": cfg.train.num_envs,
        "seeds": cfg.seeds,
        "iterations": done,
        "episodes_per_seed": episodes,
        "train_wall_s": train_s,
        "wall_s": time.time() - start,
        "train_episodes_per_s": episodes * cfg.seeds / train_s,
    }
    rundir.savez(
        out / "trajectories.npz",
        demo=demo,
        initial=first0["learned"],
        pretrained=first0["learned"],  # what hdmpjax.commands.plot_pickplace draws as the start
        initial_reference=first0["learned_reference"],
        **first,
    )
    if not cfg.physics and cfg.replay_check:  # the mean's path, searched without physics
        rundir.write_json(out / "summary.json", summary)  # kept if the replay fails
        summary["replay"] = replay_learned(cfg, first)
        print(f"C MuJoCo replay: {summary['replay']['placed']} of {cfg.seeds} seeds' means "
              "place the cylinder", flush=True)  # fmt: skip
    rundir.write_json(out / "summary.json", summary)
    return summary
