"""Seeded synthetic demonstrations for tests and experiments.

All paths are built on the minimum-jerk profile (Flash & Hogan 1985)

    s(u) = 10 u^3 - 15 u^4 + 6 u^5,   u = (t - t0) / (t_end - t0),

so x(t) = x0 + (g - x0) s(u) starts and ends at rest (s'(0) = s'(1) = 0). Offsets from
the straight line are multiplied by polynomial windows that vanish exactly, with zero
slope, at both ends, so every demo starts and ends at rest at its nominal endpoints.

Run `python -m hdmpjax.demo.generators OUT_DIR` to write the default demo files.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from hdmpjax.demo.demonstration import Demonstration, from_arrays
from hdmpjax.demo.files import save_demo

VIA_POINTS = ((20, (-0.075, -0.1, 0.1)), (55, (-0.175, 0.0, 0.05)))
"""(sample index, position) of the via-point task's targets (paper sec. IV, eq. 6)."""


def min_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile s(u) = 10u^3 - 15u^4 + 6u^5 on u in [0, 1]."""
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def _time(duration: float, rate_hz: float) -> np.ndarray:
    n = int(round(duration * rate_hz)) + 1
    return np.linspace(0.0, duration, n)


def _reach(t: np.ndarray, start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min-jerk line x0 + (g - x0) s(u); returns (positions (T, D), phase s (T,))."""
    s = min_jerk((t - t[0]) / (t[-1] - t[0]))
    return start + (end - start) * s[:, None], s


def viapoint_line(seed: int = 0) -> Demonstration:
    """The via-point task's pre-training demo: a min-jerk line that misses both via-points.

    x(t) = x0 + (g - x0) s(u) + e(u), x0 = (0, -0.15, 0.15), g = (-0.25, 0.05, 0), with
    101 samples at dt = 0.01 s. The seeded perturbation is
    e(u) = 16 u^2 (1 - u)^2 sum_{k=1..3} c_k sin(k pi u), c_k ~ N(0, I_3), scaled so
    max |e| = 5 mm; the line passes >= 3 cm from p1 (sample 20) and p2 (sample 55) of eq. 6.

    Args:
        seed: Seed of the perturbation coefficients.

    Returns:
        A 3-D Demonstration without orientation or gripper.
    """
    t = _time(1.0, 100.0)
    pos, _ = _reach(t, np.array([0.0, -0.15, 0.15]), np.array([-0.25, 0.05, 0.0]))
    u = t / t[-1]
    coef = np.random.default_rng(seed).normal(size=(3, 3))
    window = 16.0 * u**2 * (1.0 - u) ** 2
    wiggle = window[:, None] * (np.sin(np.pi * np.outer(u, [1, 2, 3])) @ coef)
    wiggle *= 0.005 / np.max(np.linalg.norm(wiggle, axis=1))
    return from_arrays(t, pos + wiggle)


def poor_detour(seed: int = 0) -> Demonstration:
    """A poor (non-expert) reach that detours far from the straight line.

    x(t) = x0 + (g - x0) s(u) + (a_side n_side + a_up n_up) 4 s (1 - s), x0 = 0,
    g = (0.2, 0.1, 0.05), 1.6 s at 125 Hz (201 samples). n_side is horizontal and
    n_up points upwards, both orthogonal to g - x0; a_side, a_up = 0.1 m + U(-3, 3) mm.
    The bump makes the path about 1.6x as long as the straight distance.

    Args:
        seed: Seed of the bump jitter.

    Returns:
        A 3-D Demonstration without orientation or gripper.
    """
    t = _time(1.6, 125.0)
    end = np.array([0.2, 0.1, 0.05])
    pos, s = _reach(t, np.zeros(3), end)
    direction = end / np.linalg.norm(end)
    side = np.array([-direction[1], direction[0], 0.0])
    side /= np.linalg.norm(side)
    up = np.cross(direction, side)
    a_side, a_up = 0.1 + np.random.default_rng(seed).uniform(-0.003, 0.003, size=2)
    bump = (4.0 * s * (1.0 - s))[:, None] * (a_side * side + a_up * up)
    return from_arrays(t, pos + bump)


def equal_height_lift(seed: int = 0) -> Demonstration:
    """A lift whose z starts and ends at the same height: the (g - x0) = 0 degenerate case.

    x = 0.2 s(u), y = 0, z = 0.05 + 4 h s (1 - s) with h = 0.1 m + U(-2, 2) mm, over 1.2 s
    at 125 Hz (151 samples).

    Args:
        seed: Seed of the lift height jitter.

    Returns:
        A 3-D Demonstration without orientation or gripper.
    """
    t = _time(1.2, 125.0)
    pos, s = _reach(t, np.array([0.0, 0.0, 0.05]), np.array([0.2, 0.0, 0.05]))
    height = 0.1 + np.random.default_rng(seed).uniform(-0.002, 0.002)
    pos[:, 2] += 4.0 * height * s * (1.0 - s)
    return from_arrays(t, pos)


def write_default_demos(out_dir: str | os.PathLike) -> list[Path]:
    """Writes viapoint_line.npz, poor_detour.npz and example.csv (seed 0) into out_dir.

    example.csv is the poor detour with a gripper column that closes (0 -> 1) half-way.

    Args:
        out_dir: Directory to write into; created if missing.

    Returns:
        The paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    detour = poor_detour(0)
    gripper = (detour.time >= detour.time[0] + 0.5 * detour.duration).astype(np.float64)
    files = {
        out / "viapoint_line.npz": viapoint_line(0),
        out / "poor_detour.npz": detour,
        out / "example.csv": from_arrays(detour.time, detour.position, gripper=gripper),
    }
    for path, demo in files.items():
        save_demo(demo, path)
    return list(files)


def main(argv: list[str] | None = None) -> None:
    """CLI entry point: writes the default demos into the given directory."""
    parser = argparse.ArgumentParser(description=write_default_demos.__doc__.splitlines()[0])
    parser.add_argument("out_dir", nargs="?", default="experiments/demos")
    for path in write_default_demos(parser.parse_args(argv).out_dir):
        print(path)


if __name__ == "__main__":
    main()
