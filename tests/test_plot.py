"""Learning-curve figures: a run of one or a few iterations shows its points."""

from pathlib import Path

import numpy as np
import pytest

from hdmpjax.commands import plot, plot_pickplace  # noqa: E402
from hdmpjax.training.logging import CSVLog  # noqa: E402

PICK_KEYS = ("success", "explore_success", "eval_return", "explore_return")


@pytest.fixture
def figures(monkeypatch):
    """The figures the plotting functions save, kept open for inspection."""
    saved = []

    def keep(fig, out, **kwargs):
        saved.append(fig)
        Path(out).write_bytes(b"png")

    monkeypatch.setattr(plot.rundir, "savefig", keep)
    monkeypatch.setattr(plot.plt, "close", lambda fig=None: None)
    return saved


def curves(fig) -> list:
    """The labelled lines (not reference lines such as ``axhline``)."""
    return [line for ax in fig.axes for line in ax.get_lines() if line.get_label()[:1] != "_"]


@pytest.mark.parametrize("iterations", [1, 3, 12])
def test_pickplace_curves_draw_markers_when_there_are_few_points(tmp_path, figures, iterations):
    values = {k: np.full((2, iterations), 0.5) for k in PICK_KEYS}
    CSVLog(tmp_path / "metrics.csv", False).write("hrl", 0, values)
    assert [p.name for p in plot.plot_curves(tmp_path)] == ["curves_success_return.png"]
    lines = curves(figures[0])
    assert len(lines) == 4 and all(len(line.get_xdata()) == iterations for line in lines)
    markers = {line.get_marker() for line in lines}
    assert markers == ({"o"} if iterations < plot_pickplace.FEW_POINTS else {"None"})


def test_goal_and_path_curves_of_one_iteration_show_the_point(tmp_path, figures):
    ones = np.ones((2, 1))
    CSVLog(tmp_path / "metrics.csv", False).write("P1", 0, {"goal_dist": ones, "path_length": ones})
    assert [p.name for p in plot.plot_curves(tmp_path)] == ["curves_goal_path.png"]
    lines = curves(figures[0])
    assert len(lines) == 2 and {line.get_marker() for line in lines} == {"o"}


def test_a_one_iteration_figure_has_coloured_points(tmp_path):
    """The PNG itself: the greedy-episode curve's colour (tab:orange) appears off the legend."""
    import matplotlib.image

    values = {k: np.full((1, 1), 0.5) for k in PICK_KEYS}
    CSVLog(tmp_path / "metrics.csv", False).write("hrl", 0, values)
    (png,) = plot.plot_curves(tmp_path)
    image = matplotlib.image.imread(png)[..., :3]
    orange = np.all(np.abs(image - np.array([1.0, 0.498, 0.055])) < 0.08, axis=-1)
    assert orange.sum() > 120  # the two legend samples alone are about 55 pixels at 120 dpi
