"""``hdmpjax train EXP [--demo FILE] [--set key=value ...] [--out DIR]``, ``--resume RUN``,
``--list``: run an experiment of ``hdmpjax.registry``.

The order is the gate's: the config and the demo are built and checked (nothing written), the
run directory is accepted (``rundir.accept``: refused if in use or holding another run), the
demo is copied into it, and the experiment's runner trains. SIGTERM / SIGINT finish the chunk
in flight and save it (exit 143 / 130); ``--resume`` continues from there.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from hdmpjax import registry


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hdmpjax train",
        description="Run an experiment: " + ", ".join(registry.EXPERIMENTS) + ".",
    )
    p.add_argument("exp", nargs="?", help="experiment name (--list describes them)")
    p.add_argument("--list", action="store_true", help="list the experiments and exit")
    demo = "train on this demonstration (hdmpjax CSV / NPZ or a UR RTDE CSV)"
    p.add_argument("--demo", type=Path, default=None, metavar="FILE", help=demo)
    grip = "gripper column of an RTDE --demo (default: gripper)"
    p.add_argument("--gripper-column", default="gripper", help=grip)
    resume = "continue the run in RUN where it stopped (same experiment, --set and demo)"
    p.add_argument("--resume", type=Path, default=None, metavar="RUN", help=resume)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--out", type=Path, default=None, help="run directory (default runs/EXP-...)")
    return p


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    if args.list:
        for e in registry.EXPERIMENTS.values():
            print(f"{e.name:16s} {e.paper}")
        return
    from hdmpjax.commands import runs
    from hdmpjax.demo import DemoError
    from hdmpjax.overrides import ConfigError
    from hdmpjax.robot.reach import UnreachableGoal
    from hdmpjax.training import rundir, runner, signals

    tiny = False
    try:
        if args.resume is not None:
            if args.exp or args.demo:
                sys.exit("error: --resume RUN takes the run's own experiment and demo")
            experiment, cfg, demo, added = runs.load_run(args.resume)
            extended = _extension(args.resume, cfg, args.overrides) if args.overrides else None
            out, record, resume = args.resume, None, True
            if added:
                print(f"resuming {out}: {runs.describe_added(cfg, added)}", flush=True)
        else:
            if args.exp is None:
                parser().error("name an experiment (hdmpjax train --list), or --resume RUN")
            experiment = registry.get(args.exp)
            overrides = list(args.overrides)
            if experiment.cpu_preset and not overrides and on_cpu():
                tiny = True
                overrides = list(experiment.cpu_preset)
                print(tiny_note(experiment, done=False), flush=True)
            _, cfg = registry.load(experiment.name, overrides)
            demo, record = None, {"experiment": experiment.name, "overrides": overrides}
            if args.demo is not None:
                cfg, demo = runs.user_demo(experiment, cfg, args.demo, args.gripper_column)
                record["demo"] = runs.demo_record(args.demo, args.gripper_column)
            out = args.out or Path("runs") / f"{experiment.name}-{time.strftime('%Y%m%d-%H%M%S')}"
            resume, added, extended = False, [], None
        experiment.check_config(cfg if extended is None else extended)
        if (note := backend_note(cfg, on_cpu())) is not None:
            print(note, flush=True)
        runner.prepare_run_dir(cfg, out, resume, record, added)  # the gate: nothing written before
        if record and "demo" in record:
            runs.copy_demo(args.demo, out, record["demo"])
        if resume and extended is not None:  # under the lock: config.json and run.json updated
            changes = runs.extend_run(out, cfg, extended, args.overrides)
            print(f"resuming {out} with {'; '.join(changes)}", flush=True)
            cfg = extended
    except registry.UnknownExperiment as err:
        sys.exit(f"error: {err}")
    except (ConfigError, DemoError, runs.RunError, rundir.RunDirError, UnreachableGoal) as err:
        sys.exit(f"error: {err}")
    except ValueError as err:  # a config value a runner's checks refuse (a case, a demo name)
        sys.exit(f"error: {err}")
    signals.Stop.install()  # SIGTERM / SIGINT from here on: finish the chunk, save, exit 143 / 130
    try:
        summary = experiment.run(cfg, out, resume=resume, demo=demo)
    except signals.Interrupted as stop:
        print(f"{stop}; resume with: hdmpjax train --resume {out}", file=sys.stderr, flush=True)
        sys.exit(stop.exit_code)
    except (rundir.RunDirError, UnreachableGoal) as err:
        sys.exit(f"error: {err}")
    except OSError as err:  # a full disk or a file system gone read-only mid-run
        sys.exit(f"error: {rundir.describe(err, out)}")
    else:
        from hdmpjax.commands.plot import plot_run

        figures = plot_run(out)
        shown = ("hrl", "flat", "demo", "pretrained", "learned", "targets", "success_rate")
        shown += ("demo_path_length_m", "learned_path_length_m", "pretrained_success")
        print(json.dumps({k: summary[k] for k in shown if k in summary}, indent=1))
        print(f"run directory: {out}\nfigures: {', '.join(map(str, figures))}")
        if tiny:
            print(tiny_note(experiment, done=True))
    finally:  # the run is done with (the process may go on: cli.main called from Python)
        rundir.RunLock.release_held(out)


SAFE_ON_RESUME = ("train.iterations", "train.time_limit_s", "train.devices")
"""Keys ``--resume RUN --set`` may change: the budget, and the devices the episodes are spread
over (the carry is replicated, so a run saved on N devices resumes on M). More iterations extend
a run (its exploration noise then anneals over the new ``train.iterations``, so the result is
not that of a run started with the longer budget); fewer than it has trained are refused."""


def _extension(run: Path, cfg, extra: list[str]):
    """The config of ``run`` with ``--set extra`` applied, when only ``SAFE_ON_RESUME`` keys change
    (None when nothing changes); exits naming the keys otherwise."""
    from hdmpjax.overrides import apply_overrides, to_dict
    from hdmpjax.training import rundir

    changed = apply_overrides(cfg, extra)
    diff = rundir.config_differences(
        json.loads(json.dumps(to_dict(cfg))), json.loads(json.dumps(to_dict(changed)))
    )
    unsafe = [d for d in diff if d.split(":")[0] not in SAFE_ON_RESUME]
    if unsafe:
        sys.exit(
            f"error: cannot resume {run} with --set: a resumed run keeps the config it was "
            f"started with, and this would change {'; '.join(unsafe)} (start a new --out; "
            f"a resume may change only {', '.join(SAFE_ON_RESUME)})"
        )
    if changed.train.total_iterations < cfg.train.total_iterations:
        sys.exit(
            f"error: cannot resume {run} with train.iterations={changed.train.iterations}: "
            f"it was started with {cfg.train.iterations} (a resume may extend a run, not "
            "shorten it)"
        )
    return changed if diff else None


def tiny_note(experiment: registry.Experiment, done: bool) -> str:
    sets = " ".join("--set " + s for s in experiment.cpu_preset)
    what = "this was" if done else "running"
    return (
        f"note: no GPU found, so {what} the tiny CPU preset of {experiment.name} ({sets}): "
        "it shows the pipeline end to end and its numbers mean nothing; the real run wants a GPU"
    )


def backend_note(cfg, cpu: bool) -> str | None:
    """A line naming the MJX backend the run's scene steps on (None for a run without one), with
    the install that makes a GPU run faster when it steps MJX-JAX for want of warp-lang, or the
    wait for MuJoCo Warp's first kernel build when its cache is empty."""
    from hdmpjax.envs.scene_config import SceneConfig, warp_installed

    env = getattr(cfg, "env", None)
    if not isinstance(env, SceneConfig):
        return None
    line = f"physics: MJX-{'Warp' if env.impl == 'warp' else 'JAX'} (env.impl={env.impl})"
    user_cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    cache = Path(os.environ.get("WARP_CACHE_PATH") or user_cache / "warp")  # Warp's own order
    if env.impl == "warp" and not (cache.is_dir() and any(cache.iterdir())):
        line += (
            f"; MuJoCo Warp builds its kernels at first use (~2.5 min on an H100; kept in {cache})"
        )
    if env.impl == "jax" and not cpu and not warp_installed():
        line += (
            "; on a GPU MJX-Warp trains pickplace ~2.4x faster: pip install -e '.[warp]' "
            "(env.impl=auto then picks it)"
        )
    return line


def on_cpu() -> bool:
    import jax

    return jax.default_backend() == "cpu"


if __name__ == "__main__":
    main()
