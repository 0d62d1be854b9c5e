"""A pick-and-place run's paths on the real arm.

``python experiments/studies/replay_pickplace.py RUN``.

For a ``pickplace`` or ``pickplace_case2`` run (``trajectories.npz``), every seed's pre-trained
and learned pose reference (the DMP's output, not what a plant measured) is played through the
UR3's IK and servos in C MuJoCo with the cylinder at that episode's start
(``ur3_cplayback.place_reference``): whether the object ends placed, and the tracked TCP path.
So a path learned without physics (``--set physics=False``) is checked on physics. Writes
``RUN/replay.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from hdmpjax.envs.ur3_cplayback import place_reference
from hdmpjax.envs.ur3_pickplace import UR3PickPlace
from hdmpjax.geometry import path_length
from hdmpjax.training.pickplace import PickPlaceConfig, env_config


def replay_run(run: Path) -> dict:
    """Per seed: the pre-trained and the learned reference's placement and path lengths."""
    saved = json.loads((run / "config.json").read_text())
    env = UR3PickPlace(env_config(PickPlaceConfig(case=int(saved.get("case", 1)))))
    paths = np.load(run / "trajectories.npz")
    demo = paths["demo"]
    report = {"demo_path_m": path_length(demo[:, :3]), "seeds": []}
    for seed, start in enumerate(paths["learned_object_start"]):
        row = {"object_start": start.tolist()}
        for name, key in (("pretrained", "pretrained"), ("learned", "learned_reference")):
            reference = paths[key][seed]
            row[name] = {"reference_path_m": path_length(reference[:, :3])}
            row[name] |= place_reference(env, reference, start)
        report["seeds"].append(row)
    return report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a pickplace run directory")
    args = parser.parse_args(argv)
    if not (args.run / "trajectories.npz").exists():
        raise SystemExit(f"error: {args.run} has no trajectories.npz (a finished pickplace run)")
    report = replay_run(args.run)
    (args.run / "replay.json").write_text(json.dumps(report, indent=1))
    print(f"demo path {report['demo_path_m']:.3f} m")
    for seed, row in enumerate(report["seeds"]):
        for name in ("pretrained", "learned"):
            r = row[name]
            print(
                f"seed {seed} {name:10s}: reference {r['reference_path_m']:.3f} m, tracked "
                f"{r['tracked_path_m']:.3f} m (max error {1e3 * r['tracking_error_max_m']:.1f} mm)"
                f", placed={r['placed']} ({1e3 * r['object_to_target_m']:.1f} mm from the target)"
                f", {r['shelf_contact_steps']} steps touching the shelf"
            )
    print(f"wrote {args.run / 'replay.json'}")


if __name__ == "__main__":
    main()
