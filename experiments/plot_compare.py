"""Learning curves of several pick-and-place runs in one figure, and a markdown table.

``python experiments/plot_compare.py RUN [RUN ...] --out FIG.png``: greedy return, path length
and success (seed means of ``metrics.csv``'s ``eval_return``, ``path_length``, ``success``)
against the episodes per seed run before the iteration (``iteration x train.num_envs``: a row's
greedy episode is that of the policy the iteration starts from) and against training wall time
at the iteration's end (the rows' ``train_wall_s`` where logged, as the black-box baselines do;
otherwise, for HRL runs, ``summary.json``'s ``train_wall_s`` spread evenly over the iterations,
which books the pre-training and compile time to them), one line per run and agent, its final
evaluation (the table's numbers) a star at the end. The table
gives the final evaluation of ``summary.json`` (or, without one, the last logged iteration) and
the episodes per seed of the whole training. ``--final eval_physics.json`` takes the table's
return, path and success from that file of each run instead (``hdmpjax eval RUN --physics``:
policies trained without physics, evaluated on MJX physics on the same episodes).
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hdmpjax.training import rundir  # noqa: E402

PANELS = (("eval_return", "greedy return"), ("path_length", "path length [m]"),
          ("success", "success"))  # fmt: skip


def _json(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {}


def load(run: Path, final_file: str = "summary.json") -> list[dict]:
    """Per agent of ``run``: its curves (seed means per iteration) and final numbers (those of
    ``run / final_file``; the wall time always from ``summary.json``)."""
    rows = list(csv.DictReader((run / "metrics.csv").open()))
    config, summary = _json(run / "config.json"), _json(run / "summary.json")
    final_report = summary if final_file == "summary.json" else _json(run / final_file)
    if not final_report:
        raise SystemExit(f"error: {run} has no {final_file}")
    num_envs = config.get("train", {}).get("num_envs", summary.get("num_envs", 1))
    unit = config.get("task", {}).get("length_unit", "")
    out = []
    for agent in sorted({r["agent"] for r in rows}):
        mine = [r for r in rows if r["agent"] == agent]
        its = np.array(sorted({int(r["iteration"]) for r in mine}))

        def mean(key, rows=mine, its=its):
            if key not in rows[0]:
                return np.full(len(its), np.nan)
            at = [[float(r[key]) for r in rows if int(r["iteration"]) == i] for i in its]
            return np.array([np.nanmean(v) if np.isfinite(v).any() else np.nan for v in at])

        wall = mean("train_wall_s")
        if np.isnan(wall).all() and "train_wall_s" in summary:
            wall = summary["train_wall_s"] * (its + 1) / len(its)
        curves = {key: mean(key) for key, _ in PANELS}
        final = {
            "return": final_report.get("return", curves["eval_return"][-1]),
            "path": final_report.get("learned_path_length_m", curves["path_length"][-1]),
            "success": final_report.get("success_rate", curves["success"][-1]),
            "wall": summary.get("train_wall_s", wall[-1]),
        }
        out.append({
            "label": f"{run.name} ({agent})", "agent": agent, "episodes": its * num_envs,
            "total": (its[-1] + 1) * num_envs,
            "wall": wall, "curves": curves, "final": final, "unit": unit,
        })  # fmt: skip
    return out


def table(lines: list[dict]) -> str:
    """Markdown: method, final return, path, success, episodes per seed, training wall time."""
    text = ["| run (method) | length unit | final return | path [m] | success | episodes | "
            "wall [s] |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for line in lines:
        f = line["final"]
        text.append(
            f"| {line['label']} | {line['unit']} | {f['return']:.3f} | {f['path']:.4f} | "
            f"{f['success']:.2f} | {int(line['total'])} | {f['wall']:.0f} |"
        )
    return "\n".join(text)


def plot(lines: list[dict], out: Path) -> Path:
    fig, axes = plt.subplots(2, len(PANELS), figsize=(4.2 * len(PANELS), 7))
    finals = {"eval_return": "return", "path_length": "path", "success": "success"}
    for line in lines:
        for col, (key, label) in enumerate(PANELS):
            ends = (line["total"], line["final"]["wall"])
            for row, x in enumerate((line["episodes"], line["wall"])):
                (drawn,) = axes[row, col].plot(
                    x, line["curves"][key], marker=".", label=line["label"]
                )  # the final evaluation (the table's numbers) as a star at the end
                axes[row, col].plot(ends[row], line["final"][finals[key]], marker="*",
                                    markersize=12, color=drawn.get_color())  # fmt: skip
                axes[row, col].set_ylabel(label)
    for row in range(2):
        axes[row, -1].set_ylim(-0.05, 1.05)  # success; NaN (not measured) without physics
    for col in range(len(PANELS)):
        axes[0, col].set_xlabel("episodes per seed")
        axes[1, col].set_xlabel("training wall time [s]")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    rundir.savefig(fig, out, dpi=120)  # atomic
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, default=Path("compare.png"))
    parser.add_argument(
        "--final", default="summary.json", help="each run's file the table's numbers come from"
    )
    args = parser.parse_args(argv)
    lines = [line for run in args.runs for line in load(run, args.final)]
    print(table(lines))
    print(plot(lines, args.out))


if __name__ == "__main__":
    main()
