"""Figures 8-11 of a pick-and-place run, and its learning curves (reads files only; no JAX)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hdmpjax.training import rundir  # noqa: E402

RATE_HZ = 125.0
FEW_POINTS = 10
"""Curves with fewer points than this are drawn with markers (one iteration is one point)."""


def curve_style(num_points: int) -> dict:
    """``plot`` keyword arguments of a learning curve: a marker per point when there are few."""
    return {"marker": "o", "markersize": 4} if num_points < FEW_POINTS else {}


def _against_time(run: Path, name: str, columns: slice, labels, title: str, data) -> Path:
    """Demo (black), pre-trained (grey) and learned (blue, seed 0) of some columns vs time."""
    fig, axes = plt.subplots(len(labels), 1, figsize=(7, 1.8 * len(labels) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    t = np.arange(data["demo"].shape[0]) / RATE_HZ
    for i, (ax, label) in enumerate(zip(axes, labels, strict=True)):
        col = columns.start + i
        ax.plot(t, data["demo"][:, col], "k-", lw=2, label="demonstration")
        ax.plot(t, data["pretrained"][0, :, col], color="tab:gray", ls="--", label="pre-trained")
        ax.plot(t, data["learned"][0, :, col], color="tab:blue", label="learned (HRL)")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    out = run / f"{name}.png"
    rundir.savefig(fig, out, dpi=120)  # atomic
    plt.close(fig)
    return out


def _curves(run: Path) -> Path:
    """Success rate (exploring batch and greedy episode) and return vs iteration, seed means."""
    rows = list(csv.DictReader((run / "metrics.csv").open()))
    its = sorted({int(r["iteration"]) for r in rows})

    def mean(key):
        return [np.mean([float(r[key]) for r in rows if int(r["iteration"]) == i]) for i in its]

    style = curve_style(len(its))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    ax1.plot(its, mean("explore_success"), label="exploring batch", **style)
    ax1.plot(its, mean("success"), label="greedy episode", **style)
    ax1.set_ylim(-0.05, 1.05)
    ax1.set_ylabel("success rate (mean over seeds)")
    ax2.plot(its, mean("explore_return"), label="exploring batch", **style)
    ax2.plot(its, mean("eval_return"), label="greedy episode", **style)
    ax2.set_ylabel("return (eq. 7)")
    for ax in (ax1, ax2):
        ax.set_xlabel("iteration")
        ax.legend(fontsize=8)
    fig.tight_layout()
    out = run / "curves_success_return.png"
    rundir.savefig(fig, out, dpi=120)  # atomic
    plt.close(fig)
    return out


def plot_pickplace(run: Path) -> list[Path]:
    """Fig. 8 (3-D TCP path), 9 (position), 10 (orientation), 11 (gripper) and the curves."""
    data = np.load(run / "trajectories.npz")
    summary = json.loads((run / "summary.json").read_text())
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    ax.plot(*data["demo"][:, :3].T, "k-", lw=2, label="demonstration")
    ax.plot(*data["pretrained"][0, :, :3].T, color="tab:gray", ls="--", label="pre-trained DMP")
    for i, path in enumerate(data["learned"]):
        ax.plot(*path[:, :3].T, color="tab:blue", alpha=0.8, label="learned" if i == 0 else None)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    rate = summary["success_rate"]
    ax.set_title(f"Pick-and-place case {summary['case']} (Fig. 8): success {rate:.0%}")
    fig.tight_layout()
    out = [run / "fig8_trajectory.png"]
    rundir.savefig(fig, out[0], dpi=120)  # atomic
    plt.close(fig)
    out.append(
        _against_time(
            run,
            "fig9_position",
            slice(0, 3),
            ("x [m]", "y [m]", "z [m]"),
            "TCP position (Fig. 9)",
            data,
        )
    )
    out.append(
        _against_time(
            run,
            "fig10_orientation",
            slice(3, 6),
            ("q1", "q2", "q3"),
            "TCP orientation, quaternion vector part (Fig. 10)",
            data,
        )
    )
    out.append(
        _against_time(
            run, "fig11_gripper", slice(6, 7), ("e (0 open, 1 closed)",), "Gripper (Fig. 11)", data
        )
    )
    out.append(_curves(run))
    return out
