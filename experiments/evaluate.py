"""``python experiments/evaluate.py RUN [--episodes N] [--seed S] [--checkpoint best]``: a
trained run's greedy policy on new episodes (new object start noise), written to
``RUN/eval.json``.

Reads ``RUN/run.json`` (experiment and overrides) and the latest checkpoint; trains nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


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
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE))
    from train import RUNNERS, load_run_config

    from hdmpjax.training.pickplace import evaluate_policy, restore_run

    experiment, cfg = load_run_config(args.run)
    if RUNNERS.get(experiment) != "run_pickplace":
        sys.exit(
            f"error: eval is implemented for pickplace and pickplace_case2, not "
            f"{experiment!r} (its summary.json holds the training run's evaluation)"
        )
    cfg = dataclasses.replace(cfg, eval_episodes=args.episodes)
    try:
        evaluate, metrics_fn, states = restore_run(args.run, cfg, args.checkpoint)
    except FileNotFoundError as err:
        sys.exit(f"error: {err}")
    except (ValueError, KeyError, TypeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        sys.exit(f"error: the checkpoint in {args.run} does not fit its config: {first}")
    report, _ = evaluate_policy(cfg, evaluate, metrics_fn, states, args.seed)
    report["seed"] = args.seed
    report["checkpoint"] = args.checkpoint
    from hdmpjax.training import rundir

    rundir.write_json(args.run / "eval.json", report)  # atomic: a crash keeps the old eval.json
    print(json.dumps(report, indent=1))
    print(f"wrote {args.run / 'eval.json'}")


if __name__ == "__main__":
    main()
