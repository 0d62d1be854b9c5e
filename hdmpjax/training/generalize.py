"""The ``generalize`` experiment (paper V-B, Fig. 6): one demo, RL to four new targets P1-P4.

For each target the hierarchical agent starts from a pre-training on the demonstration (which
ends at the initial target) and is rewarded by eq. 5 with the new target as ``g``; the targets
and seeds train side by side in one compiled batch. The report gives, per target and seed, the
final TCP distance and the first iteration at which the greedy policy came within 1 cm (the
paper: about 80-100 iterations).
"""

from __future__ import annotations

import csv
import dataclasses
import time
from pathlib import Path

import jax
import numpy as np

from hdmpjax.demo import ur3_demos
from hdmpjax.envs.scene_config import for_batch
from hdmpjax.envs.ur3_pickplace import UR3PickPlace
from hdmpjax.robot.reach import check_reachable
from hdmpjax.tasks.reach import ReachTask
from hdmpjax.tasks.ur3_plant import make_plant
from hdmpjax.training import rundir
from hdmpjax.training.builder import make_run
from hdmpjax.training.hrl_config import DMPConfig, episodes_at_once
from hdmpjax.training.logging import CSVLog
from hdmpjax.training.reach import ReachConfig, reach_demonstration
from hdmpjax.training.runner import environment, prepare_run_dir, train_chunks, trained_iterations

TARGETS = tuple(tuple(float(v) for v in p) for p in ur3_demos.GENERALIZATION_TARGETS)


@dataclasses.dataclass(frozen=True)
class GeneralizeConfig(ReachConfig):
    demo: str = "initial"
    dmp: DMPConfig = DMPConfig()
    """'unscaled', as in the runs measured so far (all 20 within 1 cm without physics)."""
    task: ReachTask = ReachTask(num_steps=250, segment_ends=(125, 250))
    goal_margin: float = 0.1
    targets: tuple[tuple[float, ...], ...] = TARGETS
    """The new targets P1..P4 [m] around the demo's end (not in the demonstration)."""


def first_within(log: Path, agent: str, seeds: int, radius: float) -> list[int | None]:
    """Per seed, the first iteration whose greedy ``goal_dist`` is within ``radius``."""
    rows = [r for r in csv.DictReader(log.open()) if r["agent"] == agent]
    out: list[int | None] = []
    for seed in range(seeds):
        hits = [
            int(r["iteration"])
            for r in rows
            if int(r["seed"]) == seed and float(r["goal_dist"]) <= radius
        ]
        out.append(min(hits) if hits else None)
    return out


class TargetLog:
    """Writes the lanes of a (targets x seeds) batch as agents ``P1..Pn``, seeds ``0..seeds-1``."""

    def __init__(self, log: CSVLog, names: list[str], seeds: int):
        self.log, self.names, self.seeds = log, names, seeds

    def drop_after(self, agent: str, iteration: int) -> None:
        for name in self.names:
            self.log.drop_after(name, iteration)

    def write(self, agent: str, first_iteration: int, metrics: dict) -> None:
        for k, name in enumerate(self.names):
            lanes = slice(k * self.seeds, (k + 1) * self.seeds)
            self.log.write(name, first_iteration, {m: v[lanes] for m, v in metrics.items()})


def run_generalize(cfg: GeneralizeConfig, out: Path, resume: bool = False, demo=None) -> dict:
    """All targets x seeds train as one vmapped batch: one compile, one run (lane ``k * seeds +
    s`` is seed ``s`` of target ``k``); each lane pre-trains on the demo (``demo``, a
    ``Demonstration`` on the task's clock, or the generated one) on its own key."""
    demo_full = reach_demonstration(cfg) if demo is None else demo
    goals = {f"P{k + 1}": target for k, target in enumerate(cfg.targets)}
    at_once = episodes_at_once(cfg, len(cfg.targets) * cfg.seeds)  # MJX-Warp's contact buffer
    env = UR3PickPlace(for_batch(cfg.env, at_once))
    check_reachable(goals, demo_full.orientation[-1], env.home_q)
    prepare_run_dir(cfg, out, resume)
    demo = np.asarray(demo_full.position)
    plant = make_plant(demo_full.orientation[0], env=env) if cfg.physics else None
    names, n = list(goals), cfg.seeds
    lanes = dataclasses.replace(cfg, seeds=len(names) * n)
    lane_goals = np.repeat(np.asarray(cfg.targets, np.float32), n, axis=0)
    start = time.time()
    _, init, chunk, evaluate = make_run(lanes, demo, True, plant, goals=lane_goals)
    log = TargetLog(CSVLog(out / "metrics.csv"), names, n)
    shown = ("goal_dist", "path_length", "eval_return")
    states, _, pre = train_chunks(lanes, out, "targets", init, chunk, log, resume, shown)
    final = np.asarray(jax.device_get(evaluate(states)).positions)
    pre = np.asarray(pre)
    summary: dict = {"environment": environment(), "targets": {}}
    paths = {"demo": demo}
    for k, (name, target) in enumerate(goals.items()):
        mine = slice(k * n, (k + 1) * n)
        paths[name], paths[f"{name}_pretrained"] = final[mine], pre[mine]
        summary["targets"][name] = {
            "target": list(target),
            "final_dist_m": np.linalg.norm(final[mine, -1] - np.asarray(target), axis=-1).tolist(),
            "pretrained_dist_m": float(np.linalg.norm(pre[k * n, -1] - np.asarray(target))),
            "first_iteration_within_1cm": first_within(
                out / "metrics.csv", name, n, cfg.task.success_radius
            ),
        }
    summary.update(trained_iterations(states, cfg.train.actor_delay))
    summary["num_envs"] = cfg.train.num_envs
    summary["wall_s"] = time.time() - start
    summary["episodes_per_s"] = (
        summary["iterations"] * cfg.train.num_envs * lanes.seeds / summary["wall_s"]
    )
    rundir.savez(out / "trajectories.npz", **paths)
    rundir.write_json(out / "summary.json", summary)
    return summary
