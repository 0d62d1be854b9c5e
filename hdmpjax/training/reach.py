"""The UR3 reach experiments in MJX: ``improve`` (paper V-A, Fig. 5) and its run directory.

The DMP (options picked by the meta-controller, forcing terms by the sub-controller) produces
the TCP position reference; the UR3 in MJX tracks it through IK and its position servos, and
the reward (eq. 5) is computed on the TCP that the physics measures.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import jax
import numpy as np

from hdmpjax.demo import ur3_demos
from hdmpjax.envs.scene_config import SceneConfig, for_batch
from hdmpjax.envs.ur3_pickplace import UR3PickPlace
from hdmpjax.geometry import path_length
from hdmpjax.rl.ddpg_config import DDPGConfig
from hdmpjax.rl.hierarchy_config import HierarchyConfig
from hdmpjax.tasks.reach import ReachTask, time_to_goal
from hdmpjax.tasks.ur3_plant import make_plant, pose_reference
from hdmpjax.training import rundir
from hdmpjax.training.builder import make_run
from hdmpjax.training.hrl_config import DMPConfig, HRLConfig, episodes_at_once
from hdmpjax.training.logging import CSVLog
from hdmpjax.training.runner import environment, prepare_run_dir, train_chunks, trained_iterations
from hdmpjax.training.train import TrainConfig

DEMOS = {"detour": ur3_demos.detour_reach, "initial": ur3_demos.initial_reach}


@dataclasses.dataclass(frozen=True)
class ReachConfig(HRLConfig):
    """The ``improve`` experiment; the training budget is a GPU one (CPU: override it down)."""

    demo: str = "detour"
    """Demonstration generator: 'detour' (V-A) or 'initial' (V-B)."""
    physics: bool = True
    """Track the DMP with the UR3 in MJX (False: the DMP output is the position)."""
    env: SceneConfig = SceneConfig()
    """The UR3 scene the arm reaches in (``hdmpjax.envs.SceneConfig``; the cylinder stands at
    its case-1 spot, out of the way)."""
    task: ReachTask = ReachTask()
    dmp: DMPConfig = DMPConfig(formulation="paper")
    """Eq. 1 as the paper writes it, ``(g - x0) f``: when the meta-controller moves a corner of
    the detour, each option's shape shrinks with its displacement, so the path shortens with the
    goals (without physics, 2 seeds, 64 episodes x 40 iterations: 0.459 m -> 0.231 / 0.268 m;
    'unscaled' kept the shape's size and reached only 0.433-0.452 m; docs/BENCHMARKS.md)."""
    hierarchy: HierarchyConfig = HierarchyConfig(sub_noise=0.1)
    sub: DDPGConfig = DDPGConfig(prior_weight=1.0)
    meta: DDPGConfig = DDPGConfig(actor_lr=3e-4, batch_size=64)
    train: TrainConfig = TrainConfig(
        num_envs=1024, iterations=60, iterations_per_chunk=10, meta_updates=32, actor_delay=10
    )
    goal_margin: float = 0.05


def replayable(references: np.ndarray, quat: np.ndarray) -> dict:
    """The learned (seeds, T + 1, 3) TCP references as the 7-D pose references that ``hdmpjax
    render`` replays and ``hdmpjax export`` writes (the held tool orientation ``quat``, gripper
    open), and the scene's untouched cylinder as the object start."""
    seeds, steps = references.shape[:2]
    quats = np.broadcast_to(np.asarray(quat, np.float64), (steps, 4))
    poses = [pose_reference(r, quats, np.zeros(steps)) for r in references]
    return {
        "learned_reference": np.asarray(poses, np.float64),
        "learned_object_start": np.tile(ur3_demos.OBJECT_CASE1, (seeds, 1)),
    }


def reach_demonstration(cfg: ReachConfig):
    """The generated demonstration ``cfg.demo`` (a ``Demonstration`` at 125 Hz)."""
    if cfg.demo not in DEMOS:
        raise ValueError(f"unknown demo {cfg.demo!r}; choose from {sorted(DEMOS)}")
    return DEMOS[cfg.demo](cfg.demo_seed)


def run_reach(cfg: ReachConfig, out: Path, resume: bool = False, demo=None) -> dict:
    """Pre-trains on the demo (``demo``, a ``Demonstration`` on the task's clock, or the
    generated one), trains the hierarchical agent, writes the run directory."""
    demo_full = reach_demonstration(cfg) if demo is None else demo
    prepare_run_dir(cfg, out, resume)
    demo = np.asarray(demo_full.position)
    if demo.shape[0] - 1 != cfg.task.num_steps:
        raise ValueError(
            f"task.num_steps={cfg.task.num_steps} but the demo has {demo.shape[0] - 1}"
        )
    env = for_batch(cfg.env, episodes_at_once(cfg))  # MJX-Warp's contact buffer
    plant = make_plant(demo_full.orientation[0], env=UR3PickPlace(env)) if cfg.physics else None
    start = time.time()
    _, init, chunk, evaluate = make_run(cfg, demo, True, plant)
    shown = ("goal_dist", "path_length", "eval_return")
    log = CSVLog(out / "metrics.csv")
    states, _, pre_positions = train_chunks(cfg, out, "hrl", init, chunk, log, resume, shown)
    train_s = time.time() - start
    trained = trained_iterations(states, cfg.train.actor_delay)
    final = jax.device_get(evaluate(states))
    learned = np.asarray(final.positions)
    goal, dt = demo[-1], cfg.task.dt

    def describe(paths):
        paths = np.asarray(paths)
        return {
            "path_length_m": [path_length(p) for p in paths],
            "time_to_goal_s": [time_to_goal(p, goal, dt, cfg.task.success_radius) for p in paths],
            "final_dist_m": [float(np.linalg.norm(p[-1] - goal)) for p in paths],
        }

    summary = {
        "environment": environment(),
        "demo": describe(demo[None]),
        "pretrained": describe(pre_positions),
        "learned": describe(learned),
        **trained,
        "wall_s": time.time() - start,
        "episodes_per_s": trained["iterations"] * cfg.train.num_envs * cfg.seeds / train_s,
    }
    rundir.savez(
        out / "trajectories.npz",
        demo=demo,
        pretrained=pre_positions,
        learned=learned,
        **replayable(np.asarray(final.references), demo_full.orientation[0]),
    )
    rundir.write_json(out / "summary.json", summary)
    return summary
