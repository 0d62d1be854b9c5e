"""``python experiments/train.py EXP [--set key=value ...] [--out DIR]``: run an experiment.

EXP names a module ``experiments/EXP.py`` whose ``config()`` returns the experiment's config.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RUNNERS = {
    "viapoint": "run_viapoint",
    "improve": "run_reach",
    "generalize": "run_generalize",
    "pickplace": "run_pickplace",
    "pickplace_case2": "run_pickplace",
    "pickplace_pibb": "run_blackbox",
    "pickplace_cmaes": "run_blackbox",
}
RESUMABLE = ("run_viapoint", "run_pickplace")


def load_experiment(name: str):
    """The module ``experiments/NAME.py``: ``config()`` and optionally ``CPU_PRESET``."""
    path = HERE / f"{name}.py"
    known = sorted(RUNNERS)
    if name not in RUNNERS or not path.exists():
        sys.exit(f"unknown experiment {name!r}; available: {', '.join(known)}")
    spec = importlib.util.spec_from_file_location(f"experiments.{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(HERE))
    spec.loader.exec_module(module)
    return module


def load_run_config(run: Path):
    """``(experiment name, config)`` of the run directory ``run`` from its ``run.json``
    (experiment and overrides); exits naming the problem when it has none."""
    from hdmpjax.overrides import apply_overrides

    record = run / "run.json"
    if not record.exists():
        sys.exit(f"error: {run} is not a run directory: it has no run.json")
    saved = json.loads(record.read_text())
    cfg = apply_overrides(load_experiment(saved["experiment"]).config(), saved["overrides"])
    return saved["experiment"], cfg


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("exp", nargs="?", help="experiment name: " + ", ".join(sorted(RUNNERS)))
    parser.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="RUN",
        help="continue the run in RUN where it stopped (same experiment and --set)",
    )
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument(
        "--out", type=Path, default=None, help="run directory (default runs/EXP-...)"
    )
    args = parser.parse_args(argv)

    from hdmpjax.overrides import ConfigError, apply_overrides, to_dict
    from hdmpjax.robot.reach import UnreachableGoal
    from hdmpjax.training import blackbox, generalize, pickplace, reach, rundir, runner

    extra: list[str] = []
    if args.resume is not None:
        record = args.resume / "run.json"
        if not record.exists():
            sys.exit(f"error: cannot resume {args.resume}: it has no run.json")
        saved = json.loads(record.read_text())
        extra = args.overrides  # checked below: a resume never ignores --set silently
        args.exp, args.overrides, args.out = saved["experiment"], saved["overrides"], args.resume
    if args.exp is None:
        parser.error("name an experiment or --resume RUN")
    experiment = load_experiment(args.exp)
    cfg = experiment.config()
    preset = getattr(experiment, "CPU_PRESET", None)
    if preset and not args.overrides and on_cpu():
        print(
            f"note: no GPU found; running the tiny CPU preset of {args.exp} "
            f"({' '.join('--set ' + s for s in preset)}) to show the pipeline end to end. "
            "Its numbers mean nothing: the real run wants a GPU."
        )
        args.overrides = list(preset)
    try:
        cfg = apply_overrides(cfg, args.overrides)
        changed = apply_overrides(cfg, extra) if extra else cfg
    except ConfigError as err:
        sys.exit(f"error: {err}")
    out = args.out or Path("runs") / f"{args.exp}-{time.strftime('%Y%m%d-%H%M%S')}"
    resume = args.resume is not None
    if extra:
        diff = rundir.config_differences(
            json.loads(json.dumps(to_dict(cfg))), json.loads(json.dumps(to_dict(changed)))
        )
        if diff:
            sys.exit(
                f"error: cannot resume {out} with --set: a resumed run keeps the config it was "
                f"started with, and this would change {'; '.join(diff)} (start a new --out)"
            )
    modules = {"run_reach": reach, "run_generalize": generalize, "run_pickplace": pickplace}
    modules["run_blackbox"] = blackbox
    module = modules.get(RUNNERS[args.exp], runner)
    if resume and RUNNERS[args.exp] not in RESUMABLE:
        sys.exit(f"error: --resume is implemented for viapoint and pickplace, not {args.exp}")
    try:  # the gate: nothing in an existing --out is written before the run is accepted
        record = None if resume else {"experiment": args.exp, "overrides": args.overrides}
        runner.prepare_run_dir(cfg, out, resume, record)
    except rundir.RunDirError as err:
        sys.exit(f"error: {err}")
    runner.Stop.install()  # SIGTERM / SIGINT from here on: finish the chunk, save, exit 143 / 130
    try:
        if RUNNERS[args.exp] in RESUMABLE:
            summary = getattr(module, RUNNERS[args.exp])(cfg, out, resume=resume)
        else:
            summary = getattr(module, RUNNERS[args.exp])(cfg, out)
    except runner.Interrupted as stop:
        print(f"{stop}; resume with: hdmpjax train --resume {out}", file=sys.stderr, flush=True)
        sys.exit(stop.exit_code)
    except (rundir.RunDirError, UnreachableGoal) as err:
        sys.exit(f"error: {err}")
    except OSError as err:  # a full disk or a file system gone read-only mid-run
        sys.exit(f"error: {rundir.describe(err, out)}")
    import plot

    figures = plot.plot_run(out)
    shown = ("hrl", "flat", "demo", "pretrained", "learned", "targets", "success_rate")
    shown += ("demo_path_length_m", "learned_path_length_m", "pretrained_success")
    print(json.dumps({k: summary[k] for k in shown if k in summary}, indent=1))
    print(f"run directory: {out}\nfigures: {', '.join(map(str, figures))}")


def on_cpu() -> bool:
    import jax

    return jax.default_backend() == "cpu"


if __name__ == "__main__":
    main()
