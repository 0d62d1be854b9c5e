"""A reach run's paths played through the UR3 arm.

``python experiments/studies/replay_reach.py RUN``.

For an ``improve`` or ``generalize`` run (``trajectories.npz``), each DMP reference (the demo,
and every seed's learned path) is sent to the env's own IK and position servos from the home
keyframe (``ur3_cplayback.playback``), with the demo's tool orientation and the gripper open.
Reports, per path, the reference's and the tracked TCP's length, the tracking error and the
final distance to the reference's end: whether a path learned without physics (``--set
physics=False``) is one the arm follows. Writes ``RUN/replay.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from hdmpjax.envs.ur3_cplayback import playback
from hdmpjax.envs.ur3_pickplace import UR3PickPlace
from hdmpjax.geometry import path_length
from hdmpjax.training.reach import DEMOS


def replay(env: UR3PickPlace, reference: np.ndarray, quat: np.ndarray) -> dict:
    """One (T + 1, 3) reference from its start: lengths, tracking error, end distance [m]."""
    steps = len(reference) - 1
    actions = np.concatenate(
        [reference[1:], np.broadcast_to(quat, (steps, 4)), np.zeros((steps, 1))], axis=1
    )
    tcp = playback(env, actions)
    reached = np.concatenate([reference[:1], tcp["tcp"]])
    return {
        "reference_path_m": path_length(reference),
        "tracked_path_m": path_length(reached),
        "tracking_error_mean_m": float(tcp["tcp_err"].mean()),
        "tracking_error_max_m": float(tcp["tcp_err"].max()),
        "end_to_reference_end_m": float(np.linalg.norm(reached[-1] - reference[-1])),
        "nonfinite": bool(tcp["nonfinite"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    args = parser.parse_args()
    config = json.loads((args.run / "config.json").read_text())
    demo = DEMOS[config.get("demo", "detour")](config.get("demo_seed", 0))
    quat = np.asarray(demo.orientation[0])
    data = np.load(args.run / "trajectories.npz")
    env = UR3PickPlace()
    report = {"demo": replay(env, data["demo"], quat)}
    for name in data.files:
        if name not in ("demo", "pretrained") and not name.endswith("_pretrained"):
            report[name] = [replay(env, p, quat) for p in data[name]]
    (args.run / "replay.json").write_text(json.dumps(report, indent=2))
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
