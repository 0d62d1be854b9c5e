"""``python experiments/studies/pickplace_landscape.py``: what eq. 7 pays for a shorter case-1 path.

The case-1 demo is cut into its five options (grasp, lifted, before the shelf, release,
destination) and replayed as DMPs with the demo's own forcing terms (eq. 4 targets, no networks),
with two of the goals that the meta-controller picks moved along the shortcut:

* ``lift`` (alpha): the lifted point moves the fraction alpha of the way to the before-shelf
  point in x-y, so the lift and the transfer become one diagonal;
* ``front`` (beta): the before-shelf point moves the fraction beta of the way to the release point
  in x, so the arm stops backing off from the shelf's opening (x 0.24) before going in.

For each (alpha, beta): the TCP path length, eq. 7's return term by term (kinematic, the object
counted as held, as ``physics=False``), and the same reference played through the UR3's IK and
servos in C MuJoCo with the cylinder (``ur3_cplayback.place_reference``): placed within 2 cm
upright. So it answers whether shorter paths that still place the object exist, and how much
of eq. 7's return they are worth: the pull that the meta-critic has to resolve. Writes ``--out``.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hdmpjax.dmp import transformation
from hdmpjax.dmp.transformation import DMPState
from hdmpjax.envs.ur3_cplayback import place_reference
from hdmpjax.envs.ur3_pickplace import UR3PickPlace
from hdmpjax.geometry import path_length
from hdmpjax.rl.hierarchy_config import HierarchyConfig
from hdmpjax.rl.pretrain import option_targets
from hdmpjax.training.hrl_config import DMPConfig
from hdmpjax.training.pickplace import PickPlaceConfig, demonstration, env_config

LIFTED, FRONT, RELEASE = 1, 2, 3  # option indices of the goals that move


def moved_goals(goals: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """The demo's (K, 7) option goals with the lifted and before-shelf points moved."""
    goals = np.array(goals, np.float32)
    goals[LIFTED, :2] += alpha * (goals[FRONT, :2] - goals[LIFTED, :2])
    goals[FRONT, 0] += beta * (goals[RELEASE, 0] - goals[FRONT, 0])
    return goals


def replay(cfg: PickPlaceConfig, demo: np.ndarray, goals: np.ndarray) -> tuple[np.ndarray, dict]:
    """(T + 1, 7) DMP positions through the options with the demo's forcing terms and ``goals``,
    and eq. 7's terms summed over the episode (velocity carried across option boundaries)."""
    system, task = cfg.dmp.system(), cfg.task
    targets = option_targets(system, demo, task.dt, task.segment_ends, cfg.dmp.min_amplitude)
    schedule = HierarchyConfig(segment_ends=task.segment_ends).schedule()
    points = task.points(demo)
    goals = jnp.asarray(goals)

    def body(carry, row):
        x, xd, x_start = carry
        t, k, n, span, f = row
        x_start = jnp.where(n == 0, x, x_start)
        tau = span * task.dt
        s = jnp.exp(-system.alpha * n * task.dt / tau)
        nxt = transformation.step(
            system,
            x_start,
            goals[k],
            tau,
            targets.scaled[k],
            DMPState(x, tau * xd, s),
            f,
            task.dt,
            targets.spans[k],
        )
        x_next, xd_next = nxt.x, nxt.v / tau
        terms = task.reward_terms(points, t + 1, x_next, xd_next, {})
        return (x_next, xd_next, x_start), (x_next, terms)

    rows = (*schedule, targets.sub_targets)
    x0 = jnp.asarray(demo[0], jnp.float32)
    _, (xs, terms) = jax.lax.scan(body, (x0, jnp.zeros_like(x0), x0), rows)
    positions = np.concatenate([demo[:1], np.asarray(xs)])
    return positions, {k: float(jnp.sum(v)) for k, v in terms.items()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alphas", type=float, nargs="+", default=[0.0, 0.25, 0.5, 0.75])
    parser.add_argument("--betas", type=float, nargs="+", default=[0.0, 0.3, 0.6])
    parser.add_argument(
        "--formulation", default="unscaled", help="DMP formulation (eq. 1 or a variant)"
    )
    parser.add_argument("--no-physics", action="store_true", help="skip the C MuJoCo check")
    parser.add_argument("--out", type=Path, default=Path("runs/pickplace_landscape.json"))
    args = parser.parse_args(argv)
    cfg = PickPlaceConfig(physics=False, dmp=DMPConfig(formulation=args.formulation))
    demo = demonstration(cfg)
    goals = np.asarray(demo[np.array(cfg.task.segment_ends)])
    env = None if args.no_physics else UR3PickPlace(env_config(cfg))
    demo_path = path_length(demo[:, :3])
    rows = []
    print(f"demo path {demo_path:.3f} m")
    for alpha, beta in itertools.product(args.alphas, args.betas):
        positions, terms = replay(cfg, demo, moved_goals(goals, alpha, beta))
        path = path_length(positions[:, :3])
        row = {"alpha": alpha, "beta": beta, "path_m": path, "return": sum(terms.values())}
        row |= {"terms": terms} | ({} if env is None else place_reference(env, positions))
        rows.append(row)
        shown = ", ".join(f"{k} {v:+.4f}" for k, v in terms.items())
        check = (
            "" if env is None else f" placed={row['placed']} ({row['object_to_target_m']:.3f} m)"
        )
        print(
            f"alpha {alpha:.2f} beta {beta:.2f}: path {path:.3f} m, return "
            f"{row['return']:+.4f} ({shown}){check}",
            flush=True,
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"demo_path_m": demo_path, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
