"""``hdmpjax render RUN | --demo case1|case2|FILE``: an MP4 and a PNG strip of key
frames of a pick-and-place episode, played through C MuJoCo with the env's controller.

A ``viapoint`` run (paper sec. IV has no robot) is drawn instead as its 3-D paths growing step
by step (demonstration, HRL and flat DDPG of seed 0, the via-points), with matplotlib.

``RUN``: the first evaluation episode of seed ``--seed-index`` of a trained pick-and-place run
(``trajectories.npz``: ``learned_reference``, the DMP's 7-D reference, and
``learned_object_start``); written to ``RUN/render.mp4`` and ``RUN/render_strip.png``.
``--demo``: the demonstration itself (the generated ``case1`` / ``case2`` demo, or a demo file
with position, orientation and gripper: CSV, NPZ or UR RTDE), no training needed; written under
``runs/``. An ``improve`` run's learned reach is replayed with its held tool orientation; a
``generalize`` run's four targets are drawn by ``hdmpjax plot``.
Headless GL and the ffmpeg dependency: ``hdmpjax/render.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def run_episode(run: Path, seed_index: int) -> tuple[np.ndarray, np.ndarray]:
    """(T + 1, 7) reference and (3,) object start of a run's seed; exits naming what is missing."""
    if not run.is_dir():
        sys.exit(f"error: {run} is not a directory")
    path = run / "trajectories.npz"
    if not path.exists():
        sys.exit(
            f"error: {run} has no trajectories.npz: not a finished pick-and-place run directory "
            "(hdmpjax train pickplace writes it at the end of training)"
        )
    record = run / "run.json"
    experiment = json.loads(record.read_text())["experiment"] if record.exists() else "pickplace"
    if experiment == "generalize":
        sys.exit(
            f"error: render replays one reference per seed; a generalize run holds four targets' "
            f"TCP paths per seed (its figure: hdmpjax plot {run})"
        )
    data = np.load(path)
    for key in ("learned_reference", "learned_object_start"):
        if key not in data:
            sys.exit(
                f"error: {path} has no {key!r} (a run written before it was recorded); re-run the "
                f"training (hdmpjax train {experiment} ...) to write it"
            )
    reference, starts = data["learned_reference"], data["learned_object_start"]
    if not 0 <= seed_index < len(reference):
        sys.exit(f"error: --seed-index {seed_index} out of range: {len(reference)} seeds in {run}")
    return reference[seed_index], starts[seed_index]


def viapoint_frames(run: Path, width: int, height: int, max_steps: int | None) -> np.ndarray:
    """Frames of the via-point task (paper sec. IV, no robot): the demonstration and each
    agent's seed-0 path drawn step by step in 3-D, with the via-points; (F, H, W, 3) uint8."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = np.load(run / "trajectories.npz")
    via = json.loads((run / "summary.json").read_text())["via_points"]
    paths = {"demonstration": data["demo"], "HRL": data["hrl"][0], "flat DDPG": data["flat"][0]}
    colours = {"demonstration": "k", "HRL": "tab:blue", "flat DDPG": "tab:red"}
    steps = len(data["demo"]) if max_steps is None else min(max_steps, len(data["demo"]))
    points = np.concatenate(list(paths.values()))
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 + 0.01
    fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
    ax = fig.add_subplot(projection="3d")
    out = []
    for t in range(1, steps + 1):
        ax.cla()
        for name, path in paths.items():
            ax.plot(*path[:t].T, color=colours[name], lw=2 if name == "HRL" else 1.2, label=name)
            ax.scatter(*path[t - 1], color=colours[name], s=15)
        ax.scatter(*np.asarray(via).T, color="tab:green", s=50, label="via-points")
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            setter(c - half, c + half)
        ax.set_title(f"via-point task, step {t - 1}")
        ax.legend(loc="upper left", fontsize=7)
        fig.canvas.draw()
        out.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return np.stack(out)


def demo_episode(demo: str, object_pos: list[float] | None) -> tuple[np.ndarray, np.ndarray]:
    """(T + 1, 7) reference of a demo (case1, case2: generated; else a file at the UR3's
    125 Hz) and the object start."""
    from hdmpjax.demo import DemoError, ur3_demos
    from hdmpjax.demo.user import load_any
    from hdmpjax.tasks.ur3_plant import pose_reference

    cases = {"case1": (ur3_demos.OBJECT_CASE1, ur3_demos.CASE1_YAW),
             "case2": (ur3_demos.OBJECT_CASE2, ur3_demos.CASE2_YAW)}  # fmt: skip
    if demo in cases:
        obj, yaw = cases[demo]
        data = ur3_demos.pick_and_place(tuple(obj), yaw=yaw)
    else:
        try:
            data = load_any(demo).resample(ur3_demos.RATE_HZ)
        except DemoError as err:
            sys.exit(f"error: {err} (--demo takes case1, case2 or a demo file)")
        obj = ur3_demos.OBJECT_CASE1
        if data.orientation is None or data.gripper is None or data.num_dims != 3:
            sys.exit(f"error: {demo} needs 3-D positions, orientation and gripper to be played")
    reference = pose_reference(data.position, data.orientation, data.gripper)
    object_pos = obj if object_pos is None else object_pos
    return np.asarray(reference), np.asarray(object_pos, np.float64)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, nargs="?", help="a pick-and-place run directory")
    parser.add_argument("--demo", help="case1, case2 or a demo NPZ instead of a run")
    parser.add_argument("--object-pos", type=float, nargs=3, help="object start of a --demo [m]")
    parser.add_argument("--seed-index", type=int, default=0, help="which seed of the run")
    parser.add_argument("--fps", type=float, default=25.0, help="frames per second (real time)")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--frames", type=int, default=6, help="key frames in the PNG strip")
    parser.add_argument("--max-steps", type=int, help="render only the first N control steps")
    parser.add_argument("--out", type=Path, help="MP4 path; the strip goes next to it")
    args = parser.parse_args(argv)
    if (args.run is None) == (args.demo is None):
        parser.error("give either a run directory or --demo")
    from hdmpjax import render  # first: it picks the GL backend before mujoco is imported

    if args.run is not None and (args.run / "run.json").exists():
        if json.loads((args.run / "run.json").read_text())["experiment"] == "viapoint":
            out = args.out or args.run / "render.mp4"
            video = viapoint_frames(args.run, args.width, args.height, args.max_steps)
            render.write_mp4(video, out, fps=args.fps)
            render.write_strip(video, out.with_name(out.stem + "_strip.png"), args.frames)
            print(json.dumps({"mp4": str(out), "frames": len(video)}, indent=1))
            return
    if args.run is not None:
        reference, object_pos = run_episode(args.run, args.seed_index)
        out = args.out or args.run / "render.mp4"
    else:
        reference, object_pos = demo_episode(args.demo, args.object_pos)
        out = args.out or Path("runs") / f"render-{Path(args.demo).stem}.mp4"
    try:
        render.ffmpeg_exe()
    except RuntimeError as err:
        sys.exit(f"error: {err}")
    from hdmpjax.envs.ur3_pickplace import SceneConfig, UR3PickPlace

    env = UR3PickPlace(SceneConfig(object_pos=tuple(float(v) for v in object_pos)))
    actions = render.reference_actions(reference[1:])[: args.max_steps]  # row 0 is the start
    every = max(1, round(1.0 / (args.fps * env.config.ctrl_dt)))
    start = time.perf_counter()
    try:
        video = render.frames(env, actions, object_pos, every, args.width, args.height)
    except RuntimeError as err:
        sys.exit(f"error: {err}")
    seconds = time.perf_counter() - start
    strip = out.with_name(out.stem + "_strip.png")
    render.write_mp4(video, out, fps=1.0 / (every * env.config.ctrl_dt))
    render.write_strip(video, strip, args.frames)
    report = {
        "mp4": str(out),
        "strip": str(strip),
        "control_steps": len(actions),
        "frames": len(video),
        "render_s": round(seconds, 2),
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
