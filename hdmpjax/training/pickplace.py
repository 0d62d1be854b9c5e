"""The pick-and-place experiments on the UR3 in MJX (paper V-C, Figs. 8-11), cases 1 and 2.

The options are 7-D DMPs over (x, y, z, q1, q2, q3, e): TCP position, orientation vector and
gripper. The meta-controller picks the goals of the three options (grasp, release, destination);
the sub-controller their forcing terms; ``UR3PosePlant`` tracks them in MJX, where the fingers
hold the cylinder by contact and friction. The reward is eq. 7 (``tasks.pickplace``); success is
the cylinder upright on the shelf within 2 cm of the place target at the end, gripper open,
measured for the greedy policy on ``eval_episodes`` new episodes per seed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hdmpjax.envs.scene_model import scene_model
from hdmpjax.envs.ur3_pickplace import UR3PickPlace
from hdmpjax.geometry import path_length
from hdmpjax.tasks.ur3_plant import UR3PosePlant
from hdmpjax.training import checkpoint, rundir
from hdmpjax.training.builder import make_run
from hdmpjax.training.hrl_config import check_buffer
from hdmpjax.training.logging import CSVLog
from hdmpjax.training.pickplace_config import (
    CASES,
    PickPlaceConfig,
    demonstration,
    env_config,
    object_position,
)
from hdmpjax.training.pickplace_eval import (
    evaluate_best,
    evaluate_run,
    evaluation_program,
    replay_learned,
    summary_keys,
)
from hdmpjax.training.runner import (
    environment,
    prepare_run_dir,
    train_chunks,
    trained_iterations,
)

# the experiment's names, importable from here (config in pickplace_config, evaluation in
# pickplace_eval)
__all__ = [
    "CASES",
    "PickPlaceConfig",
    "PickPlaceRun",
    "check_budget",
    "check_scene",
    "demonstration",
    "env_config",
    "make_pickplace",
    "object_position",
    "restore_run",
    "run_pickplace",
]


class PickPlaceRun(NamedTuple):
    """``make_run``'s ``Run`` and the episode metrics of eq. 7's task (``metrics_fn(episode)``:
    success, path, grasp / release distances, eq. 7 in metres)."""

    agent: Any
    init: Callable
    chunk: Callable
    evaluate: Callable
    metrics_fn: Callable


def check_scene(cfg: PickPlaceConfig) -> None:
    """``ValueError`` naming the ``env`` key when no scene can have it (``scene_model``; checked
    before the run directory is touched; the black-box baselines' check)."""
    scene_model(env_config(cfg))


def check_budget(cfg: PickPlaceConfig) -> None:
    """``ValueError`` naming the keys when the sub-controller's buffer cannot hold one
    iteration's transitions, ``policy`` is not one there is, or the scene cannot be built
    (checked before the run directory is touched)."""
    if cfg.policy not in ("kept", "final"):
        raise ValueError(f"policy must be 'kept' or 'final', not {cfg.policy!r}")
    check_buffer(cfg)
    check_scene(cfg)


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
    prepared = {"program": evaluate}  # compiled while the first chunk runs, or at the first call

    def compile_evaluation(like):
        try:
            prepared["program"] = evaluation_program(cfg, evaluate, like)
        except Exception as error:  # noqa: BLE001 (not the training's concern: compiled later)
            print(f"[hrl] the evaluation's compile beside training failed ({error})", flush=True)

    states, pre, pre_positions = train_chunks(
        cfg, out, "hrl", init, chunk, log, resume, shown, compile_evaluation
    )
    train_s = time.time() - start
    program = prepared["program"]
    trained = trained_iterations(states, cfg.train.actor_delay)
    seed = cfg.seed + 10_000  # every policy below on the same episodes (paired)
    moved = bool(trained["actor_iterations"])
    final, before, kept, states = evaluate_run(cfg, program, metrics_fn, states, seed, moved)
    (report, first), before = kept, before[0]
    if cfg.policy == "kept":
        beside = {"final_iterate": summary_keys(final[0])}
    else:  # the best checkpoint: what the kept policy is, at checkpoint granularity
        done = trained["iterations"]
        best = evaluate_best(cfg, out, evaluate, metrics_fn, states, final[0], done)
        beside = {"best_checkpoint": best}
    kept_iteration = np.asarray(jax.device_get(states.kept.iteration)).tolist()
    eval_s = time.time() - start - train_s
    ahead = ", compiled while training" if program is not evaluate else ""
    print(f"[hrl] evaluated in {eval_s:.0f} s ({cfg.eval_episodes} episodes per seed and policy"
          f"{ahead})", flush=True)  # fmt: skip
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
        "eval_wall_s": eval_s,
        "wall_s": time.time() - start,
        "train_episodes_per_s": trained["iterations"] * cfg.train.num_envs * cfg.seeds / train_s,
    }
    rundir.savez(out / "trajectories.npz", demo=demo, pretrained=pre_positions, **first)
    if not cfg.physics and cfg.replay_check:  # the path learned without physics, on physics
        rundir.write_json(out / "summary.json", summary)  # kept if the replay fails
        summary["replay"] = replay_learned(cfg, first)
        print(f"C MuJoCo replay: {summary['replay']['placed']} of {cfg.seeds} learned "
              "references place the cylinder", flush=True)  # fmt: skip
    rundir.write_json(out / "summary.json", summary)
    return summary


def restore_run(run: Path, cfg: PickPlaceConfig, which: str = "latest", demo=None):
    """The compiled functions of ``run``'s config (and demo) and its trained states, the
    ``latest`` or the ``best`` checkpoint (no training: the states' structure comes from
    ``jax.eval_shape``)."""
    demo = demonstration(cfg) if demo is None else np.asarray(demo)
    _, init, _, evaluate, metrics_fn = make_pickplace(cfg, demo)
    keys = jax.random.split(jax.random.PRNGKey(cfg.seed), cfg.seeds)
    states = checkpoint.restore_trained(run / "checkpoints" / "hrl", init, keys, which)
    return evaluate, metrics_fn, states
