"""``hdmpjax eval RUN [--episodes N] [--seed S] [--checkpoint best] [--policy final] [--physics]
[--with-pretrained] [--impl jax]``: a trained pick-and-place run's greedy policy on new
episodes (new object start noise), written to ``RUN/eval.json`` (``eval_physics.json`` with
``--physics``; ``--out`` names another file, so evaluations on other episode seeds do not
overwrite each other).

``--physics`` evaluates a run trained with ``physics=False`` (the fast CPU study) with the UR3 in
MJX: the policy is chosen as the run chose it (without physics), then tracked by the arm,
grasping by friction; success is measured. ``--with-pretrained`` adds, on the same episodes,
the policy the run started from (``pretrained``: the paired comparison of the summary).
``--impl`` steps the physics on another MJX backend than the run's ``env.impl`` (a run trained on
MJX-Warp on a GPU, evaluated where warp-lang is not installed: ``--impl jax``).

What is evaluated, by experiment: ``pickplace`` / ``pickplace_case2`` (HRL) the kept actors (best
greedy return in training, the last ones checked as the run checked them) or with ``--policy
final`` the last ones, the start the pre-trained actors; ``pickplace_pibb`` / ``_cmaes`` the
search's mean, the start theta0 (the demo's fit).

Rebuilds the run from ``RUN/run.json`` and ``RUN/config.json`` (experiment, config, demo copy),
takes the run's lock (refused while a training process owns the directory) and restores its
checkpoint; trains nothing. The other experiments evaluate their final policy in training
(``summary.json``): their greedy policy is deterministic on fixed episodes, so a re-run
would repeat it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--episodes", type=int, default=64, help="episodes per seed")
    parser.add_argument("--seed", type=int, default=20_000, help="PRNG seed of the episodes")
    parser.add_argument(
        "--checkpoint",
        choices=("latest", "best"),
        default="latest",
        help="the newest checkpoint or the best by greedy return",
    )
    parser.add_argument(
        "--policy",
        choices=("kept", "final"),
        default=None,
        help="HRL runs: the checkpoint's kept actors (best greedy return in training) or its "
        "last ones (default: the run's own policy setting)",
    )
    parser.add_argument(
        "--physics",
        action="store_true",
        help="a physics=False run's policy tracked by the UR3 in MJX (success measured)",
    )
    parser.add_argument(
        "--with-pretrained",
        action="store_true",
        help="also the policy the run started from on the same episodes",
    )
    parser.add_argument(
        "--impl",
        choices=("jax", "warp"),
        default=None,
        help="the MJX backend the evaluation steps (default: the run's env.impl)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="the report's file: a bare name goes into RUN (default: eval.json, "
        "eval_physics.json with --physics)",
    )
    return parser


def _report_path(args, physics_added: bool) -> Path:
    """Where the report goes, checked before the evaluation runs (a bad path would lose it)."""
    if args.out is None:
        return args.run / ("eval_physics.json" if physics_added else "eval.json")
    out = args.run / args.out if args.out.parent == Path(".") else args.out
    if out.suffix != ".json":
        sys.exit(f"error: --out must name a .json file, got {args.out}")
    if not out.parent.is_dir():
        sys.exit(f"error: --out {args.out}: no directory {out.parent}")
    return out


def evaluate_hrl(run: Path, run_cfg, cfg, demo, args) -> dict:
    """The HRL run's kept (or final) actors, and with ``--with-pretrained`` its pre-trained
    ones, on ``cfg.eval_episodes`` episodes per seed (``cfg.physics``: the plant they meet)."""
    from hdmpjax.training.pickplace import demonstration, make_pickplace, restore_run
    from hdmpjax.training.pickplace_eval import check_last, evaluate_policy, pretrained_states
    from hdmpjax.training.train import kept_states

    run_evaluate, metrics_fn, states = restore_run(run, run_cfg, args.checkpoint, demo)
    evaluate = run_evaluate
    if cfg.physics != run_cfg.physics:  # the physics plant's functions for the same states
        reference = demonstration(cfg) if demo is None else demo
        *_, evaluate, metrics_fn = make_pickplace(cfg, reference)
    policy = args.policy or cfg.policy
    if args.with_pretrained:
        paired, _ = evaluate_policy(cfg, evaluate, metrics_fn, pretrained_states(states), args.seed)
    if policy == "kept":  # the run's own check of the last actors (check_last), as it ran
        states = kept_states(check_last(run_cfg, run_evaluate, states))
    report, _ = evaluate_policy(cfg, evaluate, metrics_fn, states, args.seed)
    report["policy"] = policy
    if args.with_pretrained:
        report["pretrained"] = paired
    return report


def evaluate_search(run: Path, run_cfg, cfg, demo, args) -> dict:
    """The black-box search's mean, and with ``--with-pretrained`` theta0 (the demo's fit, where
    the search started), on ``cfg.eval_episodes`` episodes per seed."""
    import jax
    import jax.numpy as jnp

    from hdmpjax.training import checkpoint
    from hdmpjax.training.blackbox import make_blackbox
    from hdmpjax.training.pickplace import demonstration
    from hdmpjax.training.pickplace_eval import evaluate_policy

    if args.policy is not None:
        sys.exit("error: --policy chooses among an HRL run's actors; a search's policy is its mean")
    demo = demonstration(cfg) if demo is None else demo
    trained = make_blackbox(run_cfg, demo)
    keys = jax.random.split(jax.random.PRNGKey(run_cfg.seed), run_cfg.seeds)
    directory = run / "checkpoints" / run_cfg.blackbox.method
    states = checkpoint.restore_trained(directory, trained.init, keys, args.checkpoint)
    z = jax.vmap(trained.optimizer.mean)(states.opt)
    plant = trained if cfg.physics == run_cfg.physics else make_blackbox(cfg, demo)
    report, _ = evaluate_policy(cfg, plant.evaluate, plant.metrics_fn, z, args.seed)
    report.update(policy="mean", iteration=int(jax.device_get(states.iteration).reshape(-1)[0]))
    if args.with_pretrained:
        zeros = jnp.zeros_like(z)
        report["pretrained"], _ = evaluate_policy(
            cfg, plant.evaluate, plant.metrics_fn, zeros, args.seed
        )
    return report


def _on_backend(run: Path, run_cfg, impl: str | None):
    """``run_cfg`` with its scene stepped on ``impl`` (None: the run's own ``env.impl``); exits
    naming the install, or ``--impl jax``, when the run's backend is MJX-Warp and warp-lang is
    not installed here (the two backends agree to 0.2 mm on the demo, docs/PHYSICS.md)."""
    from hdmpjax.envs.scene_config import warp_installed

    env = getattr(run_cfg, "env", None)
    if env is None:
        return run_cfg
    if impl is not None:
        return dataclasses.replace(run_cfg, env=dataclasses.replace(env, impl=impl))
    if env.impl == "warp" and not warp_installed():
        sys.exit(
            f"error: {run} was trained on MJX-Warp (env.impl=warp) and warp-lang is not "
            "installed here: pip install -e '.[warp]', or evaluate it on MJX-JAX with --impl jax"
        )
    return run_cfg


def main(argv: list[str] | None = None) -> None:
    args = _parser().parse_args(argv)
    from hdmpjax import registry
    from hdmpjax.commands.runs import RunError, describe_added, load_run
    from hdmpjax.training import rundir

    try:
        experiment, run_cfg, demo, added = load_run(args.run)
    except RunError as err:
        sys.exit(f"error: {err}")
    if not experiment.evaluate:
        sys.exit(
            f"error: eval restores pick-and-place runs; the final greedy evaluation of "
            f"{experiment.name} run {args.run} is in its summary.json (deterministic episodes: "
            f"a re-run repeats it)"
        )
    run_cfg = _on_backend(args.run, run_cfg, args.impl)
    if args.episodes < 1:
        sys.exit(f"error: --episodes must be >= 1, got {args.episodes}")
    out = _report_path(args, args.physics and not run_cfg.physics)
    try:  # held to the end of the process: no training run writes checkpoints meanwhile
        rundir.RunLock(args.run).acquire()
    except (rundir.RunDirError, OSError) as err:
        sys.exit(f"error: {err}")
    if added:
        print(f"{args.run}: {describe_added(run_cfg, added)}", flush=True)
    cfg = dataclasses.replace(run_cfg, eval_episodes=args.episodes)
    if args.physics:
        cfg = dataclasses.replace(cfg, physics=True)
    print(f"restoring {args.run} and compiling its evaluation ({args.episodes} episodes per seed"
          f"{', MJX physics' if cfg.physics else ''})", flush=True)  # fmt: skip
    try:
        report = registry.resolve(experiment.evaluate)(args.run, run_cfg, cfg, demo, args)
    except FileNotFoundError as err:
        sys.exit(f"error: {err}")
    except (ValueError, KeyError, TypeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        sys.exit(f"error: the checkpoint in {args.run} does not fit its config: {first}")
    report.update(seed=args.seed, checkpoint=args.checkpoint, physics=cfg.physics)
    if hasattr(cfg, "env"):
        report["impl"] = cfg.env.impl
    rundir.write_json(out, report)  # atomic: a crash keeps the old one
    print(json.dumps(report, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
