"""Fit DMPs to a demonstration and improve them with hierarchical RL on MuJoCo MJX.

Commands: ``train EXP`` (``--demo FILE``, ``--resume RUN``, ``--list``), ``eval RUN``,
``plot RUN``, ``render RUN``, ``export RUN``, ``fit DEMO`` and ``bench``. ``fit`` reads any
demonstration file: hdmpjax CSV or NPZ (``hdmpjax.demo``) or a UR RTDE recording (recognised by
its ``actual_TCP_pose_0`` column); ``export`` writes a pick-and-place or improve run's learned
reference in those RTDE columns at 125 Hz. ``bench [dmp|physics|pickplace|pretrain]`` runs
the benchmark scripts of ``experiments/`` (a source checkout).
"""

from __future__ import annotations

import argparse
import json
import runpy
import sys
from pathlib import Path

COMMANDS = {
    "train": "hdmpjax.commands.train",
    "eval": "hdmpjax.commands.evaluate",
    "render": "hdmpjax.commands.render",
    "plot": "hdmpjax.commands.plot",
}
"""Subcommands that hand all their arguments to a module's ``main(argv)``."""
EXPERIMENTS_DIR = Path(__file__).resolve().parents[1] / "experiments"
BENCH_SUITES = {
    "dmp": "benchmark.py",
    "physics": "bench_physics.py",
    "pickplace": "bench_pickplace_train.py",
    "pretrain": "bench_pretrain.py",
}
"""``hdmpjax bench SUITE ...``: the script of ``experiments/`` each suite runs (its own options
after the name; ``hdmpjax bench SUITE --help``). Without a suite name: ``dmp`` (DMP rows and,
with ``--train-batches``, the fused training step vs a Python loop)."""


def _bench(argv: list[str]) -> None:
    suite = argv[0] if argv and not argv[0].startswith("-") else "dmp"
    if suite not in BENCH_SUITES:
        sys.exit(f"error: unknown bench suite {suite!r}; choose from {', '.join(BENCH_SUITES)}")
    script = EXPERIMENTS_DIR / BENCH_SUITES[suite]
    if not script.exists():
        sys.exit(f"error: {script} not found; `bench` needs a source checkout of hdmpjax")
    rest = argv[1:] if argv and argv[0] == suite else argv
    sys.argv = [str(script), *rest]
    sys.path.insert(0, str(EXPERIMENTS_DIR))  # the scripts import each other (bench_train)
    runpy.run_path(str(script), run_name="__main__")


def fit(args: argparse.Namespace) -> None:
    """Fits a DMP to a demonstration and reports the reproduction error."""
    from hdmpjax import dmp
    from hdmpjax.demo import DemoError
    from hdmpjax.demo.user import load_any

    try:
        demo = load_any(args.demo, args.gripper_column)
    except DemoError as err:
        sys.exit(f"error: {err}")
    demo = demo.resample(args.rate)
    system = dmp.DMPSystem(formulation=args.formulation)
    try:
        rbf = dmp.fit_rbf(system, demo.position, demo.dt, args.basis, integrator=args.integrator)
    except ValueError as err:
        sys.exit(f"error: {args.demo}: {err}")
    path = rbf.rollout(system, demo.num_samples - 1, demo.dt)
    steps = {"1 ms": 1e-3, "2x the step": 2 * demo.dt}
    if abs(demo.dt / 1e-3 - round(demo.dt / 1e-3)) > 1e-6:
        steps.pop("1 ms")  # 1 ms does not divide the step: compared at no common sample
    report = {
        "demo": str(args.demo),
        "samples": demo.num_samples,
        "rate_hz": args.rate,
        "dims": demo.num_dims,
        "formulation": args.formulation,
        "basis": args.basis,
        "integrator": args.integrator,
        "rmse_m": dmp.rmse(path, demo.position),
        "final_error_m": float(((path[-1] - demo.position[-1]) ** 2).sum() ** 0.5),
        "rmse_m_when_run_at": {
            k: dmp.reproduction_rmse(system, rbf, demo.position, demo.dt, h)
            for k, h in steps.items()
        },
    }
    print(json.dumps(report, indent=1))


def export(args: argparse.Namespace) -> None:
    """Writes a pick-and-place or ``improve`` run's learned TCP reference (the greedy policy's
    DMP output of one seed) as an RTDE-column CSV at 125 Hz, for servoL on the robot."""
    import numpy as np

    from hdmpjax.demo import from_arrays
    from hdmpjax.demo.rtde import save_rtde_csv
    from hdmpjax.geometry import vector_to_quat

    path = args.run / "trajectories.npz"
    if not path.exists():
        sys.exit(f"error: {args.run} has no trajectories.npz: not a finished run directory")
    data = np.load(path)
    if "learned_reference" not in data:
        sys.exit(
            f"error: {path} has no 'learned_reference' (export takes pickplace, baseline and "
            "improve runs)"
        )
    refs = data["learned_reference"]
    if not 0 <= args.seed_index < len(refs):
        sys.exit(f"error: --seed-index {args.seed_index} out of range: {len(refs)} seeds")
    ref = np.asarray(refs[args.seed_index], np.float64)
    if not np.all(np.isfinite(ref)):
        sys.exit(f"error: the reference of seed {args.seed_index} is not finite; not exported")
    quat = np.asarray(vector_to_quat(ref[:, 3:6]), np.float64)
    time = np.arange(len(ref)) / 125.0
    demo = from_arrays(time, ref[:, :3], quat, np.clip(ref[:, 6], 0.0, 1.0))
    out = args.out or args.run / f"learned_seed{args.seed_index}_rtde.csv"
    save_rtde_csv(demo, out, args.gripper_column)
    print(json.dumps({"csv": str(out), "samples": len(ref), "rate_hz": 125.0}, indent=1))


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in COMMANDS:  # before argparse, which would take a leading --option
        import importlib

        importlib.import_module(COMMANDS[argv[0]]).main(argv[1:])
        return
    if argv and argv[0] == "bench":
        _bench(argv[1:])
        return
    parser = argparse.ArgumentParser(
        prog="hdmpjax",
        description=__doc__.split("\n\n")[0],
        epilog="hdmpjax COMMAND --help describes a command's options.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser("train", help="run an experiment (hdmpjax train --list)")
    train.add_argument("rest", nargs=argparse.REMAINDER)
    evaluate = sub.add_parser("eval", help="a trained run's greedy policy on new episodes")
    evaluate.add_argument("rest", nargs=argparse.REMAINDER)
    render = sub.add_parser("render", help="MP4 + key-frame strip of a run's episode or a demo")
    render.add_argument("rest", nargs=argparse.REMAINDER)
    plot = sub.add_parser("plot", help="redraw a run directory's figures")
    plot.add_argument("rest", nargs=argparse.REMAINDER)
    bench = sub.add_parser("bench", help="run a benchmark suite: dmp, physics, pickplace, pretrain")
    bench.add_argument("rest", nargs=argparse.REMAINDER)
    fit_p = sub.add_parser("fit", help="fit a DMP to a demonstration file, report the error")
    fit_p.add_argument("demo", type=Path)
    fit_p.add_argument("--rate", type=float, default=125.0, help="resample to this rate [Hz]")
    fit_p.add_argument("--basis", type=int, default=50, help="number of RBF basis functions")
    fit_p.add_argument("--gripper-column", default=None, help="gripper column of an RTDE CSV")
    fit_p.add_argument(
        "--formulation", default="paper", choices=("paper", "unscaled", "pastor", "rotated")
    )
    fit_p.add_argument(
        "--integrator",
        default="rk4",
        choices=("rk4", "euler"),
        help="rk4: the continuous fit, runs at any step (default); euler: exact at the demo's "
        "step only",
    )
    export_p = sub.add_parser("export", help="a run's learned trajectory as an RTDE-column CSV")
    export_p.add_argument("run", type=Path)
    export_p.add_argument("--seed-index", type=int, default=0)
    export_p.add_argument("--gripper-column", default="gripper")
    export_p.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)  # the script subcommands are listed for --help only
    if args.command == "export":
        export(args)
    else:
        fit(args)


if __name__ == "__main__":
    main()
