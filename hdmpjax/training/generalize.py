"""The ``generalize`` experiment (paper V-B, Fig. 6): one demo, RL to four new targets P1-P4.

For each target the hierarchical agent starts from the same pre-training on the demonstration
(which ends at the initial target) and is rewarded by eq. 5 with the new target as ``g``. The
report gives, per target and seed, the final TCP distance and the first iteration at which the
greedy policy came within 1 cm (the paper: about 80-100 iterations).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import time
from pathlib import Path

import jax
import numpy as np

from hdmpjax.demo import ur3_demos
from hdmpjax.envs.ur3_pickplace import UR3PickPlace
from hdmpjax.robot.reach import check_reachable
from hdmpjax.tasks.reach import ReachTask
from hdmpjax.tasks.ur3_plant import make_plant
from hdmpjax.training.logging import CSVLog
from hdmpjax.training.reach import DEMOS, ReachConfig
from hdmpjax.training.runner import environment, prepare_run_dir, train_chunks
from hdmpjax.training.viapoint import make_run

TARGETS = tuple(tuple(float(v) for v in p) for p in ur3_demos.GENERALIZATION_TARGETS)


@dataclasses.dataclass(frozen=True)
class GeneralizeConfig(ReachConfig):
    demo: str = "initial"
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


def run_generalize(cfg: GeneralizeConfig, out: Path) -> dict:
    demo_full = DEMOS[cfg.demo](cfg.demo_seed)
    goals = {f"P{k + 1}": target for k, target in enumerate(cfg.targets)}
    check_reachable(goals, demo_full.orientation[-1], UR3PickPlace().home_q)
    prepare_run_dir(cfg, out, resume=False)
    demo = np.asarray(demo_full.position)
    plant = make_plant(demo_full.orientation[0]) if cfg.physics else None
    log = CSVLog(out / "metrics.csv")
    summary: dict = {"environment": environment(), "targets": {}}
    paths = {"demo": demo}
    start = time.time()
    for k, target in enumerate(cfg.targets):
        name = f"P{k + 1}"
        cfg_k = dataclasses.replace(cfg, task=dataclasses.replace(cfg.task, target=tuple(target)))
        _, init, chunk, evaluate = make_run(cfg_k, demo, True, plant)
        shown = ("goal_dist", "path_length", "eval_return")
        states, _, pre = train_chunks(cfg_k, out, name, init, chunk, log, False, shown)
        final = np.asarray(jax.device_get(evaluate(states)).positions)
        paths[name], paths[f"{name}_pretrained"] = final, np.asarray(pre)
        summary["targets"][name] = {
            "target": list(target),
            "final_dist_m": np.linalg.norm(final[:, -1] - np.asarray(target), axis=-1).tolist(),
            "pretrained_dist_m": float(np.linalg.norm(np.asarray(pre)[0, -1] - np.asarray(target))),
            "first_iteration_within_1cm": first_within(
                out / "metrics.csv", name, cfg.seeds, cfg.task.success_radius
            ),
        }
    summary["wall_s"] = time.time() - start
    np.savez(out / "trajectories.npz", **paths)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
