"""``hdmpjax eval RUN [--episodes N] [--seed S] [--checkpoint best] [--policy final] [--physics]
[--with-pretrained]``: a trained pick-and-place run's greedy policy on new episodes (new object
start noise), written to ``RUN/eval.json`` (``eval_physics.json`` with ``--physics``).

``--physics`` evaluates a run trained with ``physics=False`` (the fast CPU study) with the UR3 in
MJX: the kept actors are chosen as the run chose them (without physics), then tracked by the
arm, grasping by friction; success is measured. ``--with-pretrained`` adds the pre-trained
policy on the same episodes (``pretrained``: the paired comparison of the summary).

Rebuilds the run from ``RUN/run.json`` (experiment, overrides, demo copy) and restores its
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


def main(argv: list[str] | None = None) -> None:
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
        help="the checkpoint's kept actors (best greedy return in training) or its last ones "
        "(default: the run's own policy setting)",
    )
    parser.add_argument(
        "--physics",
        action="store_true",
        help="a physics=False run's policy tracked by the UR3 in MJX (success measured)",
    )
    parser.add_argument(
        "--with-pretrained",
        action="store_true",
        help="also the pre-trained policy on the same episodes",
    )
    args = parser.parse_args(argv)
    from hdmpjax.commands.runs import RunError, describe_added, load_run

    try:
        experiment, cfg, demo, added = load_run(args.run)
    except RunError as err:
        sys.exit(f"error: {err}")
    if added:
        print(f"{args.run}: {describe_added(cfg, added)}", flush=True)
    if not experiment.evaluate:
        sys.exit(
            f"error: eval restores pick-and-place runs; a {experiment.name} run's final greedy "
            f"evaluation is in its summary.json (deterministic episodes: a re-run repeats it)"
        )
    from hdmpjax.training.pickplace import demonstration, make_pickplace, restore_run
    from hdmpjax.training.pickplace_eval import check_last, evaluate_policy, pretrained_states

    run_cfg, cfg = cfg, dataclasses.replace(cfg, eval_episodes=args.episodes)
    if args.physics:
        cfg = dataclasses.replace(cfg, physics=True)
    print(f"restoring {args.run} and compiling its evaluation ({args.episodes} episodes per seed"
          f"{', MJX physics' if cfg.physics else ''})", flush=True)  # fmt: skip
    try:
        run_evaluate, metrics_fn, states = restore_run(args.run, run_cfg, args.checkpoint, demo)
        evaluate = run_evaluate
        if cfg.physics != run_cfg.physics:  # the physics plant's functions for the same states
            reference = demonstration(cfg) if demo is None else demo
            *_, evaluate, metrics_fn = make_pickplace(cfg, reference)
    except FileNotFoundError as err:
        sys.exit(f"error: {err}")
    except (ValueError, KeyError, TypeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        sys.exit(f"error: the checkpoint in {args.run} does not fit its config: {first}")
    policy = args.policy or cfg.policy
    if args.with_pretrained:
        paired, _ = evaluate_policy(cfg, evaluate, metrics_fn, pretrained_states(states), args.seed)
    if policy == "kept":  # the run's own check of the last actors (check_last), as it ran
        from hdmpjax.training.train import kept_states

        states = kept_states(check_last(run_cfg, run_evaluate, states))
    report, _ = evaluate_policy(cfg, evaluate, metrics_fn, states, args.seed)
    report.update(seed=args.seed, checkpoint=args.checkpoint, policy=policy, physics=cfg.physics)
    if args.with_pretrained:
        report["pretrained"] = paired
    from hdmpjax.training import rundir

    name = "eval_physics.json" if cfg.physics != run_cfg.physics else "eval.json"
    rundir.write_json(args.run / name, report)  # atomic: a crash keeps the old one
    print(json.dumps(report, indent=1))
    print(f"wrote {args.run / name}")


if __name__ == "__main__":
    main()
