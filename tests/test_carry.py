"""What every device call carries: the working tree travels with the wheels and MJX-Warp's
parts inside one call's 64 MiB (experiments/carry_check.sh), so committed figures are
64-colour palette PNGs (experiments/shrink_png.py), which keeps them legible."""

import subprocess
import sys
from pathlib import Path

import matplotlib
import numpy as np
from PIL import Image

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_shrink_keeps_a_line_plot_and_makes_it_smaller(tmp_path):
    sys.path.insert(0, str(ROOT / "experiments"))
    import shrink_png

    fig, ax = plt.subplots(figsize=(6, 4))
    t = np.linspace(0, 1, 200)
    for k in range(4):
        ax.plot(t, np.sin(2 * np.pi * (k + 1) * t), label=f"seed {k}")
    ax.legend()
    path = tmp_path / "curves.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    original = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    before, after = shrink_png.shrink(path)
    shrunk = Image.open(path)
    assert shrunk.mode == "P" and after < before / 2
    pixels = np.asarray(shrunk.convert("RGB"), dtype=float)
    assert pixels.shape == original.shape
    assert np.abs(pixels - original).mean() < 2.0  # of 255: the same plot to the eye
    assert shrink_png.shrink(path) == (after, after)  # a palette PNG is left as it is


def test_committed_figures_are_palette_pngs():
    tracked = subprocess.run(["git", "ls-files", "*.png"], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.split()  # fmt: skip
    full_colour = [p for p in tracked if Image.open(ROOT / p).mode != "P"]
    assert not full_colour, f"run experiments/shrink_png.py on {full_colour}"
