"""The pick-and-place experiments on the UR3 in MJX (paper V-C, Figs. 8-11), cases 1 and 2.

The options are 7-D DMPs over (x, y, z, q1, q2, q3, e): TCP position, orientation vector and
gripper. The meta-controller picks the goals of the three options (grasp, release, destination);
the sub-controller their forcing terms; ``UR3PosePlant`` tracks them in MJX, where the fingers
hold the cylinder by contact and friction. The reward is eq. 7 (``tasks.pickplace``); success is
the cylinder upright on the shelf within 2 cm of the place target at the end, gripper open,
measured for the greedy policy on ``eval_episodes`` new episodes per seed.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hdmpjax.demo import ur3_demos
from hdmpjax.envs.ur3_pickplace import SceneConfig, UR3PickPlace, object_start
from hdmpjax.geometry import path_length
from hdmpjax.rl.ddpg import DDPGConfig
from hdmpjax.rl.hierarchical import HierarchyConfig
from hdmpjax.tasks.pickplace import PickPlaceTask
from hdmpjax.tasks.ur3_plant import UR3PosePlant, pose_reference
from hdmpjax.training import checkpoint, rundir
from hdmpjax.training.builder import DMPConfig, HRLConfig, make_run
from hdmpjax.training.logging import CSVLog
from hdmpjax.training.runner import (
    environment,
    prepare_run_dir,
    train_chunks,
    trained_iterations,
)
from hdmpjax.training.train import TrainConfig, keep_better, kept_states

CASES = {
    1: (tuple(ur3_demos.OBJECT_CASE1), float(ur3_demos.CASE1_YAW)),
    2: (tuple(ur3_demos.OBJECT_CASE2), float(ur3_demos.CASE2_YAW)),
}


@dataclasses.dataclass(frozen=True)
class PickPlaceConfig(HRLConfig):
    """``pickplace`` (case 1) and ``pickplace_case2``; the training budget is a GPU one."""

    case: int = 1
    """1: the horizontal/vertical demo; 2: the same with the object moved (paper V-C)."""
    physics: bool = True
    """Track the DMP with the UR3 in MJX. False: the DMP's output is the pose, the object counts
    as held (G = 0) and success is not measured (NaN); a fast CPU study of eq. 7's path and
    goal terms only, not a result."""
    env: SceneConfig = SceneConfig(object_pos=None, object_noise=0.005, max_contact_points=16)
    """The UR3 scene (``hdmpjax.envs.SceneConfig``): the object's start ``env.object_pos``
    (before its noise; the case's when None), whose uniform xy noise ``env.object_noise``
    (half-width 5 mm, in training and evaluation) and the MJX contact cap 16, which keeps the
    open-loop placement and the friction grasp (docs/PHYSICS.md) at 1.7x the uncapped step rate
    on the GPU. A user's demo (``--demo``) must grasp at ``env.object_pos``; the generated one
    is made for it."""
    eval_episodes: int = 32
    """Greedy evaluation episodes per seed after training (new PRNG keys)."""
    policy: str = "kept"
    """The policy a run reports as its result: ``kept``, per seed the actors with the best
    greedy return seen in training (``train.KeptPolicy``: the pre-trained policy is the floor, a
    conservative update), or ``final``, the last iterate. The summary reports beside it, on the
    same new episodes, the last iterate (``final_iterate``) or, with ``final``, the best
    checkpoint, and the pre-trained policy (``pretrained_eval``)."""
    pretrain_iters: int = 100_000
    """Adam steps of actor pre-training: the 1350-step, 7-D demo needs more than the via-point's
    20k (at 20k the pre-trained DMP was up to 2 cm off; at 100k 1.9 cm max, the grasp 6 mm)."""
    task: PickPlaceTask = PickPlaceTask()
    dmp: DMPConfig = DMPConfig(formulation="rotated")
    """``rotated``: f turned and stretched with the option's displacement, so that goals moved
    towards the shortcut shorten the path (under ``unscaled`` every such move lengthened it;
    docs/BENCHMARKS.md, the landscape study)."""
    goal_margin: float = 0.05
    hierarchy: HierarchyConfig = HierarchyConfig(
        sub_noise=0.1,
        meta_noise=0.01,
        meta_dims=3,
        meta_monte_carlo=True,
        split_exploration=True,
        option_noise=(1.0, 3.0, 3.0, 1.0, 1.0),
    )
    """The meta-controller picks goal positions (as the paper's V-C meta does); its critic learns
    from Monte-Carlo option returns of episodes that move one goal with the rest greedy (see
    ``HierarchyConfig``). With TD targets and both levels exploring at once its goal gradient
    was 100-1000x off eq. 7's pull (docs/BENCHMARKS.md). The via-points (options
    2 and 3) explore 3 cm, the goals that eq. 7 ties to points 1 cm."""
    sub: DDPGConfig = DDPGConfig(prior_weight=2.0, normalize_q=True)
    meta: DDPGConfig = DDPGConfig(
        actor_lr=3e-4, batch_size=64, prior_weight=20.0, normalize_q=True, residual_critic=True
    )
    """Both actors are held near their pre-trained outputs, with the Q term scaled by 1/mean|Q|
    (TD3+BC): a dropped object costs 50 per second of G(t) against returns of -36, and with the
    unscaled term one such exploring episode made the meta critic's Q jump and the grasp goal
    move 6-24 cm. The meta-critic sees the goal as its offset from the pre-trained one
    (``residual_critic``: standardised by the centimetre exploration, not by the goals' spread
    over the options), and prior 20 holds the grasp and release goals while the critic's
    gradient moves them (prior 5: a larger first-update dip; CPU study in docs/BENCHMARKS.md)."""
    train: TrainConfig = TrainConfig(
        num_envs=128,
        iterations=30,
        iterations_per_chunk=5,
        sub_updates=64,
        meta_updates=32,
        actor_delay=5,
        sub_buffer=700_000,
        meta_buffer=1_600,
        time_limit_s=420.0,
    )
    """128 episodes per iteration and seed (5 seeds: 640 in one batch), 30 iterations, within
    420 s of pre-training + compile + training on one H100, so the whole run with its
    evaluation ends within 10 minutes. The meta buffer holds the last 5 iterations' option
    returns (64 meta episodes x 5 options each): Monte-Carlo returns of older greedy policies
    go stale."""


def object_position(cfg: PickPlaceConfig) -> tuple[float, float, float]:
    """Where the object starts (before its noise): ``cfg.env.object_pos`` or the case's."""
    if cfg.case not in CASES:
        raise ValueError(f"unknown case {cfg.case}; choose from {sorted(CASES)}")
    pos = cfg.env.object_pos
    if pos is None:
        return CASES[cfg.case][0]
    if len(pos) != 3 or not np.all(np.isfinite(pos)):
        raise ValueError(f"env.object_pos must be 3 finite numbers [m], got {pos}")
    return tuple(float(v) for v in pos)


def demonstration(cfg: PickPlaceConfig) -> np.ndarray:
    """The generated (T + 1, 7) demonstration (x, y, z, q1, q2, q3, e) at 125 Hz of the case
    (with the object at ``object_position(cfg)``)."""
    obj = object_position(cfg)
    demo = ur3_demos.pick_and_place(obj, cfg.demo_seed, yaw=CASES[cfg.case][1])
    return np.asarray(pose_reference(demo.position, demo.orientation, demo.gripper), np.float64)


def env_config(cfg: PickPlaceConfig) -> SceneConfig:
    """``cfg.env`` with the object where the case (or ``env.object_pos``) puts it."""
    return dataclasses.replace(cfg.env, object_pos=object_position(cfg))


class PickPlaceRun(NamedTuple):
    """``make_run``'s ``Run`` and the episode metrics of eq. 7's task (``metrics_fn(episode)``:
    success, path, grasp / release distances, eq. 7 in metres)."""

    agent: Any
    init: Callable
    chunk: Callable
    evaluate: Callable
    metrics_fn: Callable


def check_budget(cfg: PickPlaceConfig) -> None:
    """``ValueError`` naming the keys when the sub-controller's buffer cannot hold one
    iteration's transitions, or ``policy`` is not one there is (checked before the run
    directory is touched)."""
    if cfg.policy not in ("kept", "final"):
        raise ValueError(f"policy must be 'kept' or 'final', not {cfg.policy!r}")
    per_iteration = cfg.train.num_envs * cfg.task.num_steps
    if per_iteration > cfg.train.sub_buffer:
        raise ValueError(
            f"train.sub_buffer={cfg.train.sub_buffer} cannot take one iteration's "
            f"{per_iteration} transitions (train.num_envs x task.num_steps); raise it"
        )


def make_pickplace(cfg: PickPlaceConfig, demo: np.ndarray) -> PickPlaceRun:
    """The agent and its compiled ``init``, ``chunk`` and ``evaluate`` (``make_run``)."""
    check_budget(cfg)
    plant = UR3PosePlant(UR3PickPlace(env_config(cfg))) if cfg.physics else None
    points = cfg.task.points(demo)
    unmeasured = {"on_shelf": jnp.nan, "finger_closure": jnp.zeros(()), "nonfinite": False}

    def reward_fn(t, x, xd, info):
        return cfg.task.reward_terms(points, t, x, xd, info)

    def metrics_fn(episode):
        info = episode.final_info if cfg.physics else unmeasured
        outcome = cfg.task.outcome(points, episode.positions, info)
        return {**outcome, "return_m": cfg.task.eq7_in_metres(episode.reward_terms)}

    run = make_run(cfg, demo, True, plant, reward_fn, metrics_fn)
    return PickPlaceRun(*run, metrics_fn)


def run_pickplace(cfg: PickPlaceConfig, out: Path, resume: bool = False, demo=None) -> dict:
    """Pre-trains on the demo (``demo``, a (T + 1, 7) array, or the generated one), trains,
    evaluates the greedy policy; writes the run directory."""
    check_budget(cfg)
    prepare_run_dir(cfg, out, resume)
    demo = demonstration(cfg) if demo is None else np.asarray(demo)
    start = time.time()
    _, init, chunk, evaluate, metrics_fn = make_pickplace(cfg, demo)
    shown = ("success", "explore_success", "path_ratio", "eval_return")
    log = CSVLog(out / "metrics.csv")
    states, pre, pre_positions = train_chunks(cfg, out, "hrl", init, chunk, log, resume, shown)
    train_s = time.time() - start
    trained = trained_iterations(states, cfg.train.actor_delay)
    seed = cfg.seed + 10_000  # every policy below on the same episodes (paired)
    final, first = evaluate_policy(cfg, evaluate, metrics_fn, states, seed)
    before, first_before = final, first  # actors that never moved are the pre-trained policy
    if trained["actor_iterations"]:
        pre_states = pretrained_states(states)
        before, first_before = evaluate_policy(cfg, evaluate, metrics_fn, pre_states, seed)
    if cfg.policy == "kept":
        states = check_last(cfg, evaluate, states) if trained["actor_iterations"] else states
        report, first = kept_report(cfg, evaluate, metrics_fn, states, seed, (final, first),
                                    (before, first_before))  # fmt: skip
        beside = {"final_iterate": summary_keys(final)}
    else:  # the best checkpoint: what the kept policy is, at chunk granularity
        report = final
        done = trained["iterations"]
        beside = {
            "best_checkpoint": evaluate_best(cfg, out, evaluate, metrics_fn, states, final, done)
        }
    kept_iteration = np.asarray(jax.device_get(states.kept.iteration)).tolist()
    pre = jax.device_get(pre)
    summary = {
        "environment": environment(),
        "case": cfg.case,
        **report,
        "demo_path_length_m": path_length(demo[:, :3]),
        "policy": cfg.policy,
        "kept_iteration_per_seed": kept_iteration,
        **beside,
        "pretrained_eval": before,
        "improved_seeds": int(
            np.sum(np.array(report["return_per_seed"]) > before["return_per_seed"])
        ),
        "pretrained_success": np.asarray(pre["pretrained_success"]).tolist(),
        "pretrained_path_length_m": np.asarray(pre["pretrained_path_length"]).tolist(),
        "num_envs": cfg.train.num_envs,
        "seeds": cfg.seeds,
        **trained,
        "train_wall_s": train_s,
        "wall_s": time.time() - start,
        "train_episodes_per_s": trained["iterations"] * cfg.train.num_envs * cfg.seeds / train_s,
    }
    rundir.savez(out / "trajectories.npz", demo=demo, pretrained=pre_positions, **first)
    rundir.write_json(out / "summary.json", summary)
    return summary


def evaluate_policy(cfg: PickPlaceConfig, evaluate, metrics_fn, states, seed: int):
    """The greedy policy of every seed on ``cfg.eval_episodes`` new episodes (object start noise
    drawn from ``seed``): success rate, path length, tracking error and reward terms; and of each
    seed's first episode the measured and the reference 7-D paths and the object's start."""
    n = cfg.eval_episodes
    keys = jax.random.split(jax.random.PRNGKey(seed), cfg.seeds * n).reshape(cfg.seeds, n, -1)
    episodes = evaluate(states, keys)
    # HierarchicalAgent.start resets the plant with the second half of the episode key; the
    # starts come without a model (an eager vmap(env.reset) ran MJX forward op by op: minutes)
    plant_keys = jax.vmap(lambda k: jax.random.split(k)[1])(keys[:, 0])
    starts = jax.vmap(lambda k: object_start(env_config(cfg), k))(plant_keys)
    first = {
        "learned": np.asarray(jax.device_get(episodes.positions[:, 0])),
        "learned_reference": np.asarray(jax.device_get(episodes.references[:, 0])),
        "learned_object_start": np.asarray(jax.device_get(starts)),
    }
    outcome = jax.device_get(jax.vmap(jax.vmap(metrics_fn))(episodes))
    gap = episodes.positions[..., :3] - episodes.references[..., :3]
    tracking = np.linalg.norm(np.asarray(jax.device_get(gap)), axis=-1)
    terms = jax.device_get(episodes.reward_terms)
    returns = np.sum(np.asarray(jax.device_get(episodes.extrinsic)), -1)
    success = np.asarray(outcome["success"])
    report = {
        "success_rate": float(success.mean()),
        "success_rate_per_seed": success.mean(axis=1).tolist(),
        "eval_episodes": int(success.size),
        "learned_path_length_m": float(np.mean(outcome["path_length"])),
        "learned_path_length_per_seed_m": np.mean(outcome["path_length"], axis=1).tolist(),
        "grasp_dist_m": float(np.mean(outcome["grasp_dist"])),
        "release_dist_m": float(np.mean(outcome["release_dist"])),
        "tracking_error_mean_m": float(tracking.mean()),
        "tracking_error_max_m": float(tracking.max()),
        "reward_terms": {k: float(np.mean(v)) for k, v in terms.items()},
        "return": float(np.mean(returns)),
        "return_per_seed": np.mean(returns, axis=1).tolist(),
        "return_m": float(np.mean(outcome["return_m"])),
        "return_m_per_seed": np.mean(outcome["return_m"], axis=1).tolist(),
        "nonfinite_episodes": int(np.sum(outcome["nonfinite"])),
    }
    return report, first


def kept_report(cfg: PickPlaceConfig, evaluate, metrics_fn, states, seed: int, final, before):
    """``evaluate_policy`` of the kept policy; ``final`` or ``before`` (each ``(report, first)``
    on the same episodes) when every seed kept the last or the pre-trained actors (those of an
    iteration at most ``train.actor_delay``, before any actor update), saving an evaluation."""
    kept = np.asarray(jax.device_get(states.kept.iteration)).reshape(-1)
    done = np.asarray(jax.device_get(states.iteration)).reshape(-1)
    if np.all(kept == done):
        return final
    if np.all(kept <= cfg.train.actor_delay):
        return before
    return evaluate_policy(cfg, evaluate, metrics_fn, kept_states(states), seed)


def check_last(cfg: PickPlaceConfig, evaluate, states):
    """``states`` whose kept policy has the last actors as one more candidate. Training checks
    an iterate's greedy return in the next iteration's batch, so the last one is unchecked; here
    it is measured on ``eval_episodes`` greedy episodes per seed of their own (keys apart from the
    evaluation's) and kept per seed where its mean return beats the kept one. Deterministic in
    ``states``: ``hdmpjax eval`` repeats the choice on the restored checkpoint."""
    n = cfg.eval_episodes
    keys = jax.random.split(jax.random.PRNGKey(cfg.seed + 30_000), cfg.seeds * n)
    episodes = evaluate(states, keys.reshape(cfg.seeds, n, -1))
    returns = jnp.mean(jnp.sum(episodes.extrinsic, axis=-1), axis=-1)
    kept = jax.vmap(keep_better)(states.kept, states.agent, returns, states.iteration)
    return states.replace(kept=kept)


def pretrained_states(states):
    """``states`` with both actors set back to their pre-trained parameters (``prior_actor``):
    the pre-trained policy, evaluated on the same episodes as the trained one (paired)."""
    agent = states.agent
    return states.replace(
        agent=agent.replace(
            sub=agent.sub.replace(actor=agent.sub.prior_actor),
            meta=agent.meta.replace(actor=agent.meta.prior_actor),
        )
    )


def evaluate_best(
    cfg: PickPlaceConfig, out: Path, evaluate, metrics_fn, like, final=None, done: int = -1
) -> dict:
    """The best ``hrl`` checkpoint (best greedy return seen in training) on the same evaluation
    episodes as the final parameters: the final ones come one actor update after any greedy
    check, so a run can hold the task in every logged iteration and still lose it at the end.
    When the best checkpoint is the final one (its step is ``done``), ``final``'s report is
    reused: the same parameters on the same episodes."""
    directory = out / "checkpoints" / "hrl"
    step = checkpoint.best_step(directory)
    if step is None:
        return {}
    if step == done and final is not None:
        report = final
    else:
        states = checkpoint.restore(directory, like, step)
        report, _ = evaluate_policy(cfg, evaluate, metrics_fn, states, cfg.seed + 10_000)
    return {"iteration": step, **summary_keys(report)}


def summary_keys(report: dict) -> dict:
    """The headline entries of an ``evaluate_policy`` report (for the policies beside the
    result)."""
    keys = ("success_rate", "success_rate_per_seed", "learned_path_length_m",
            "learned_path_length_per_seed_m", "grasp_dist_m", "release_dist_m", "return",
            "return_per_seed", "return_m")  # fmt: skip
    return {k: report[k] for k in keys}


def restore_run(run: Path, cfg: PickPlaceConfig, which: str = "latest", demo=None):
    """The compiled functions of ``run``'s config (and demo) and its trained states, the
    ``latest`` or the ``best`` checkpoint (no training: the states' structure comes from
    ``jax.eval_shape``)."""
    if which not in ("latest", "best"):
        raise ValueError(f"checkpoint must be 'latest' or 'best', not {which!r}")
    demo = demonstration(cfg) if demo is None else np.asarray(demo)
    _, init, _, evaluate, metrics_fn = make_pickplace(cfg, demo)
    keys = jax.random.split(jax.random.PRNGKey(cfg.seed), cfg.seeds)
    like = jax.eval_shape(init, keys)[0]
    directory = run / "checkpoints" / "hrl"
    step = checkpoint.best_step(directory) if which == "best" else None
    states = checkpoint.restore(directory, like, step)
    return evaluate, metrics_fn, states
