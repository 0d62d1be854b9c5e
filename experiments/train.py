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
RUNNERS = {"viapoint": "run_viapoint", "improve": "run_reach", "generalize": "run_generalize"}


def load_config(name: str):
    path = HERE / f"{name}.py"
    known = sorted(RUNNERS)
    if name not in RUNNERS or not path.exists():
        sys.exit(f"unknown experiment {name!r}; available: {', '.join(known)}")
    spec = importlib.util.spec_from_file_location(f"experiments.{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.config()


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

    from hdmpjax.overrides import ConfigError, apply_overrides
    from hdmpjax.training import generalize, reach, runner

    if args.resume is not None:
        record = args.resume / "run.json"
        if not record.exists():
            sys.exit(f"error: cannot resume {args.resume}: it has no run.json")
        saved = json.loads(record.read_text())
        args.exp, args.overrides, args.out = saved["experiment"], saved["overrides"], args.resume
    if args.exp is None:
        parser.error("name an experiment or --resume RUN")
    cfg = load_config(args.exp)
    try:
        cfg = apply_overrides(cfg, args.overrides)
    except ConfigError as err:
        sys.exit(f"error: {err}")
    out = args.out or Path("runs") / f"{args.exp}-{time.strftime('%Y%m%d-%H%M%S')}"
    resume = args.resume is not None
    if not resume:
        out.mkdir(parents=True, exist_ok=True)
        record = {"experiment": args.exp, "overrides": args.overrides}
        (out / "run.json").write_text(json.dumps(record))
    module = {"run_reach": reach, "run_generalize": generalize}.get(RUNNERS[args.exp], runner)
    if resume and RUNNERS[args.exp] != "run_viapoint":
        sys.exit(f"error: --resume is implemented for viapoint only, not {args.exp}")
    try:
        if RUNNERS[args.exp] == "run_viapoint":
            summary = runner.run_viapoint(cfg, out, resume=resume)
        else:
            summary = getattr(module, RUNNERS[args.exp])(cfg, out)
    except runner.ResumeError as err:
        sys.exit(f"error: {err}")
    sys.path.insert(0, str(HERE))
    import plot

    figures = plot.plot_run(out)
    shown = ("hrl", "flat", "demo", "pretrained", "learned", "targets")
    print(json.dumps({k: summary[k] for k in shown if k in summary}, indent=1))
    print(f"run directory: {out}\nfigures: {', '.join(map(str, figures))}")


if __name__ == "__main__":
    main()
