"""How close the pre-trained pick-and-place policy comes to the demonstration, against the
pre-training's step size and length.

``python experiments/studies/pretrain_accuracy.py EXPERIMENT "label: key=value ..." ...`` runs,
for each labelled set of overrides (on top of EXPERIMENT's config), only the pre-training of
every seed (``make_pickplace(...).init``) and the greedy evaluation of the pre-trained actors
on ``eval_episodes`` new episodes per seed (``evaluate_policy``, the episodes ``pickplace``'s
summary uses), and prints one JSON line per set: the final regression losses (sub-actor: eq. 4's
forcing targets; meta-actor: the demo's option end points), the greedy eq. 7 return and its
terms, the TCP path, and the wall time of init (pre-training and compile). The black-box
baselines start from the demo's exact RBF fit (``blackbox`` theta0, 0.26 mm off the demo);
HRL's actors start from this regression, so its error is where HRL starts.

``--outputs`` instead fits one seed's sub-actor alone on the same targets (``fit_actor``) and
prints, per option, the RMS error of each output on the demo's own goals (the un-jittered copy)
beside each output's target RMS: which outputs the loss spends its fit on.
"""

from __future__ import annotations

import json
import sys
import time

import jax
import numpy as np

from hdmpjax import registry
from hdmpjax.rl.regression import fit_actor
from hdmpjax.training.builder import build
from hdmpjax.training.hrl_config import pretrain_settings
from hdmpjax.training.pickplace import demonstration, make_pickplace
from hdmpjax.training.pickplace_eval import evaluate_policy


def measure(experiment: str, overrides: list[str]) -> dict:
    """Pre-trains every seed of ``experiment`` under ``overrides``; the pre-trained policy's
    losses, greedy return, terms and path (``evaluate_policy``), and init's wall time."""
    _, cfg = registry.load(experiment, overrides)
    demo = demonstration(cfg)
    _, init, _, evaluate, metrics_fn = make_pickplace(cfg, demo)
    keys = jax.random.split(jax.random.PRNGKey(cfg.seed), cfg.seeds)
    start = time.time()
    states, report, positions = jax.block_until_ready(init(keys))
    wall = time.time() - start
    result, _ = evaluate_policy(cfg, evaluate, metrics_fn, states, cfg.seed + 10_000)
    gap = np.linalg.norm(np.asarray(positions)[..., :3] - demo[None, :, :3], axis=-1)
    return {
        "init_s": round(wall, 1),
        "sub_loss": np.asarray(report["sub_loss"]).tolist(),
        "meta_loss": np.asarray(report["meta_loss"]).tolist(),
        "probe_to_demo_max_m": float(gap.max()),
        "return": result["return"],
        "return_per_seed": result["return_per_seed"],
        "path_m": result["learned_path_length_m"],
        "grasp_dist_m": result["grasp_dist_m"],
        "release_dist_m": result["release_dist_m"],
        "reward_terms": result["reward_terms"],
    }


def output_errors(experiment: str, overrides: list[str]) -> dict:
    """Seed 0's sub-actor fitted alone; per option the RMS error of each output on the demo's
    goals (``option_targets`` lays the samples out option by option, copy 0 un-jittered)."""
    _, cfg = registry.load(experiment, overrides)
    agent, targets = build(cfg, demonstration(cfg), True, None)
    variables, losses = fit_actor(
        jax.random.PRNGKey(0), agent.sub.actor, targets.sub_inputs, targets.sub_targets,
        cfg.pretrain_iters, **pretrain_settings(cfg),
    )  # fmt: skip
    error = np.asarray(agent.sub.actor.apply(variables, targets.sub_inputs) - targets.sub_targets)
    ends = (0, *cfg.task.segment_ends)
    rows, per_option = 0, []
    for k in range(len(ends) - 1):
        n = ends[k + 1] - ends[k]
        per_option.append(np.sqrt(np.mean(error[rows : rows + n] ** 2, axis=0)).round(3).tolist())
        rows += n * cfg.goal_copies
    return {
        "final_loss": float(losses[-1]),
        "target_rms": np.sqrt(np.mean(np.asarray(targets.sub_targets) ** 2, 0)).round(1).tolist(),
        "rmse_per_option": per_option,
    }


def main(argv: list[str]) -> None:
    outputs = "--outputs" in argv
    argv = [a for a in argv if a != "--outputs"]
    if len(argv) < 2:
        sys.exit(__doc__)
    experiment = argv[0]
    for spec in argv[1:]:
        label, _, sets = spec.partition(":")
        row = (output_errors if outputs else measure)(experiment, sets.split())
        print(json.dumps({"label": label.strip(), "overrides": sets.split(), **row}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
