"""Figures from a run directory (reads files only; no JAX): ``hdmpjax plot RUN``."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hdmpjax.commands.plot_pickplace import curve_style  # noqa: E402
from hdmpjax.training import rundir  # noqa: E402


def plot_viapoint(run: Path) -> list[Path]:
    """Fig. 3: demonstration, HRL and flat trajectories and the via-points; learning curves."""
    data = np.load(run / "trajectories.npz")
    summary = json.loads((run / "summary.json").read_text())
    fig = plt.figure(figsize=(11, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(*data["demo"].T, "k-", lw=2, label="demonstration")
    for name, style in (("hrl", "tab:blue"), ("flat", "tab:red")):
        for i, traj in enumerate(data[name]):
            ax.plot(
                *traj.T, color=style, alpha=0.7, lw=1, label=f"{name.upper()}" if i == 0 else None
            )
    for i, p in enumerate(summary["via_points"]):
        ax.scatter(*p, color="tab:green", s=60, marker="o", label="via-points" if i == 0 else None)
    ax.scatter(*data["demo"][0], color="k", s=40, marker="o", label="start")
    ax.scatter(*data["demo"][-1], color="k", s=60, marker="x", label="goal")
    points = np.concatenate([data["demo"], *data["hrl"], *data["flat"]])
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 + 0.01
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(c - half, c + half)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("Via-point task (Fig. 3)")
    ax2 = fig.add_subplot(1, 2, 2)
    rows = list(csv.DictReader((run / "metrics.csv").open()))
    for name, colour in (("hrl", "tab:blue"), ("flat", "tab:red")):
        for key, ls in (("via1_dist", "-"), ("via2_dist", "--")):
            its = sorted({int(r["iteration"]) for r in rows if r["agent"] == name})
            mean = [
                np.mean(
                    [float(r[key]) for r in rows if r["agent"] == name and int(r["iteration"]) == i]
                )
                for i in its
            ]
            label = f"{name.upper()} {key.split('_')[0]}"
            ax2.plot(its, mean, ls, color=colour, label=label, **curve_style(len(its)))
    ax2.axhline(0.01, color="gray", lw=0.8, ls=":")
    ax2.set_yscale("log")
    ax2.set_xlabel("iteration")
    ax2.set_ylabel("distance at the via-point's step [m] (mean over seeds)")
    ax2.legend(fontsize=8)
    return [_save(fig, run / "fig3_viapoint.png")]


def _save(fig, out: Path) -> Path:
    """Lays out ``fig``, writes it to ``out`` (120 dpi) and closes it."""
    fig.tight_layout()
    rundir.savefig(fig, out, dpi=120)  # atomic
    plt.close(fig)
    return out


def _save_3d(fig, ax, title: str, out: Path) -> Path:
    """Labels a 3-D path figure in metres, writes it to ``out`` and closes it."""
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, out)


def plot_reach(run: Path) -> list[Path]:
    """Fig. 5: demonstration, pre-trained DMP and learned TCP paths (measured in MJX)."""
    data = np.load(run / "trajectories.npz")
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    ax.plot(*data["demo"].T, "k-", lw=2, label="demonstration")
    ax.plot(*data["pretrained"][0].T, color="tab:gray", lw=1, ls="--", label="pre-trained DMP")
    for i, path in enumerate(data["learned"]):
        ax.plot(
            *path.T, color="tab:blue", lw=1, alpha=0.8, label="learned (HRL)" if i == 0 else None
        )
    ax.scatter(*data["demo"][0], color="k", s=30, label="start")
    ax.scatter(*data["demo"][-1], color="k", marker="x", s=60, label="goal")
    return [
        _save_3d(
            fig,
            ax,
            "Improving a poor demonstration (Fig. 5), UR3 TCP in MJX",
            run / "fig5_improve.png",
        )
    ]


def plot_generalize(run: Path) -> list[Path]:
    """Fig. 6: the demonstration and the learned TCP paths to the new targets P1..P4."""
    data = np.load(run / "trajectories.npz")
    summary = json.loads((run / "summary.json").read_text())
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    ax.plot(*data["demo"].T, "k-", lw=2, label="demonstration")
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for i, (name, info) in enumerate(summary["targets"].items()):
        colour = colours[i % len(colours)]
        for j, path in enumerate(data[name]):
            ax.plot(*path.T, color=colour, lw=1, alpha=0.8, label=name if j == 0 else None)
        ax.scatter(*info["target"], color=colour, marker="x", s=60)
    return [
        _save_3d(fig, ax, "Generalisation to new targets (Fig. 6)", run / "fig6_generalize.png")
    ]


def plot_curves(run: Path) -> list[Path]:
    """Learning curves from ``metrics.csv`` alone, for a run stopped before its final evaluation
    (no ``summary.json`` / ``trajectories.npz``): pick-and-place success and return, or the
    greedy distance to the goal and path length of each agent (seed means)."""
    rows = list(csv.DictReader((run / "metrics.csv").open()))
    if rows and "success" in rows[0]:
        from hdmpjax.commands.plot_pickplace import _curves

        return [_curves(run)]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for agent in sorted({r["agent"] for r in rows}):
        mine = [r for r in rows if r["agent"] == agent]
        its = sorted({int(r["iteration"]) for r in mine})
        for ax, key in zip(axes, ("goal_dist", "path_length"), strict=True):
            at = [[float(r[key]) for r in mine if int(r["iteration"]) == i] for i in its]
            ax.plot(its, [np.mean(v) for v in at], label=agent, **curve_style(len(its)))
    axes[0].axhline(0.01, color="gray", lw=0.8, ls=":")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("greedy final distance to the goal [m]")
    axes[1].set_ylabel("greedy TCP path length [m]")
    for ax in axes:
        ax.set_xlabel("iteration")
        ax.legend(fontsize=8)
    return [_save(fig, run / "curves_goal_path.png")]


def plot_run(run: Path) -> list[Path]:
    """The figures of whichever experiment wrote ``run`` (only its learning curves if it
    stopped before the final evaluation)."""
    if not (run / "summary.json").exists() or not (run / "trajectories.npz").exists():
        if not (run / "metrics.csv").exists():
            raise FileNotFoundError(f"{run} has neither a summary.json nor a metrics.csv")
        print(f"note: {run} has no final evaluation (stopped before it); plotting its curves")
        return plot_curves(run)
    if (run / "run.json").exists():
        from hdmpjax import registry

        return registry.get(json.loads((run / "run.json").read_text())["experiment"]).plot(run)
    data = np.load(run / "trajectories.npz")  # a run made by calling a runner directly
    if "case" in json.loads((run / "summary.json").read_text()):
        from hdmpjax.commands.plot_pickplace import plot_pickplace

        return plot_pickplace(run)
    if "P1" in data.files:
        return plot_generalize(run)
    return plot_reach(run) if "learned" in data.files else plot_viapoint(run)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="hdmpjax plot", description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    args = parser.parse_args(argv)
    if not args.run.is_dir():
        parser.exit(1, f"error: {args.run} is not a directory\n")
    try:
        paths = plot_run(args.run)
    except FileNotFoundError as err:
        parser.exit(1, f"error: {err}\n")
    for path in paths:
        print(path)


if __name__ == "__main__":
    main()
