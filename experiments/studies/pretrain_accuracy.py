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
"""

from __future__ import annotations

import json
import sys
import time

import jax
import numpy as np

from hdmpjax import registry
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


def main(argv: list[str]) -> None:
    if len(argv) < 2:
        sys.exit(__doc__)
    experiment = argv[0]
    for spec in argv[1:]:
        label, _, sets = spec.partition(":")
        row = measure(experiment, sets.split())
        print(json.dumps({"label": label.strip(), "overrides": sets.split(), **row}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
