"""Does MJX tracking change ``improve``'s reward?

``python experiments/studies/reach_tracking_check.py``.

Pre-trains the ``improve`` agent (paper V-A) on the detour demo, then runs ``--episodes``
exploring episodes and one greedy episode with the UR3 in MJX tracking the DMP. Eq. 5's path
term is computed on the TCP that MJX measures, the critics see the DMP's own state; this
reports, per episode and per option, the measured and the reference path length, their
correlation over the exploring episodes, the tracking error and the final distance to the goal.
A correlation near 1 and sub-millimetre errors mean the physics passes the meta-controller the
reward of the path it asked for. Writes ``--out`` (JSON). CPU: ~5 min at 8 episodes.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hdmpjax.demo import ur3_demos
from hdmpjax.overrides import apply_overrides
from hdmpjax.tasks.ur3_plant import make_plant
from hdmpjax.training.builder import make_run, trainer_reward
from hdmpjax.training.reach import ReachConfig


def option_lengths(paths: np.ndarray, ends: tuple[int, ...]) -> np.ndarray:
    """(N, T + 1, D) paths -> (N, options) path length of each option's steps."""
    steps = np.linalg.norm(np.diff(paths, axis=1), axis=-1)
    bounds = (0, *ends)
    pairs = zip(bounds[:-1], bounds[1:], strict=True)
    return np.stack([steps[:, a:b].sum(1) for a, b in pairs], axis=1)


def check(episodes: int, seed: int) -> dict:
    cfg = apply_overrides(ReachConfig(), ["seeds=1", f"train.num_envs={episodes}"])
    demo_full = ur3_demos.detour_reach(cfg.demo_seed)
    demo = np.asarray(demo_full.position)
    agent, init, _, _ = make_run(cfg, demo, True, make_plant(demo_full.orientation[0]))
    states, _, _ = init(jax.random.split(jax.random.PRNGKey(seed), 1))
    state = jax.tree_util.tree_map(lambda x: x[0], states)
    reward = trainer_reward(cfg, jnp.asarray(demo[-1], jnp.float32))
    x0 = jnp.asarray(demo[0], jnp.float32)
    run = jax.jit(jax.vmap(lambda k, e: agent.episode(state.agent, reward, x0, k, e)))
    scales = jnp.concatenate([jnp.ones(episodes), jnp.zeros(1)])  # the last lane is greedy
    out = jax.device_get(run(jax.random.split(jax.random.PRNGKey(seed + 1), episodes + 1), scales))
    measured, reference = np.asarray(out.positions), np.asarray(out.references)
    ends = cfg.task.segment_ends
    lm, lr = option_lengths(measured, ends), option_lengths(reference, ends)
    error = np.linalg.norm(measured - reference, axis=-1)
    return {
        "episodes": episodes,
        "path_measured_m": lm.sum(1).tolist(),
        "path_reference_m": lr.sum(1).tolist(),
        "option_correlation": [
            float(np.corrcoef(lm[:episodes, k], lr[:episodes, k])[0, 1]) for k in range(len(ends))
        ],
        "tracking_error_mean_m": error.mean(1).tolist(),
        "tracking_error_max_m": error.max(1).tolist(),
        "final_dist_m": np.linalg.norm(measured[:, -1] - demo[-1], axis=-1).tolist(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/reach_tracking_check.json"))
    args = parser.parse_args()
    if args.episodes < 2:
        parser.error("--episodes must be at least 2 (a correlation needs two episodes)")
    start = time.time()
    report = check(args.episodes, args.seed) | {"wall_s": time.time() - start}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    for key in ("option_correlation", "path_measured_m", "path_reference_m"):
        print(key, np.round(report[key], 4).tolist())
    worst = max(report["tracking_error_max_m"]) * 1e3
    print(f"tracking error max {worst:.2f} mm; wrote {args.out}")


if __name__ == "__main__":
    main()
