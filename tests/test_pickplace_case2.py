"""Pick-and-place case 2 (paper V-C, the object moved): the tiny MJX run of its own experiment.

Without physics, so that ``make test`` runs the pick-and-place pipeline (pre-training, a
training chunk, evaluation, figures, ``hdmpjax eval``) in about a minute; the MJX version is
case 1's slow test.
"""

import json

import numpy as np
import pytest
from test_pickplace import CPU  # the case-1 run's tiny budget

from hdmpjax import cli
from hdmpjax.demo import ur3_demos
from hdmpjax.envs.scene_config import warp_installed
from hdmpjax.tasks.pickplace import PickPlaceTask


def test_tiny_pickplace_case2_run_goes_to_the_moved_object(tmp_path, capsys):
    """``hdmpjax train pickplace_case2`` end to end on CPU: its demo grasps the moved object, and
    the pre-trained-then-trained policy's grasp lands near it, not near case 1's object. Without
    physics (the DMP's output is the pose): the MJX pipeline is case 1's test, and this one
    then costs seconds after pre-training instead of ~5 minutes of MJX on 2 cores."""
    out = tmp_path / "pp2"
    overrides = [*CPU, "physics=False", "train.actor_delay=0"]  # the actors move once
    cli.main(
        ["train", "pickplace_case2", "--out", str(out), *sum((["--set", s] for s in overrides), [])]
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["case"] == 2 and summary["nonfinite_episodes"] == 0
    # the chunk compiled while the device pre-trained, the evaluation while it trained
    printed = capsys.readouterr().out
    assert "compiled in" in printed and "beside pre-training" in printed
    assert "compiled while training" in printed
    replay = summary["replay"]  # the learned reference on physics (C MuJoCo), from case 2's start
    assert replay["seeds"] == 1 and np.isfinite(replay["object_to_target_m_per_seed"]).all()
    traj = np.load(out / "trajectories.npz")
    grasp = PickPlaceTask().grasp_step
    moved, first = np.asarray(ur3_demos.OBJECT_CASE2[:2]), np.asarray(ur3_demos.OBJECT_CASE1[:2])
    np.testing.assert_allclose(traj["demo"][grasp, :2], moved, atol=1e-6)  # case 2's own demo
    # 2000 pre-training steps: the grasp lands 2.0 cm from the moved object's grasp point (CPU);
    # case 1's object is 8 cm away
    assert summary["grasp_dist_m"] < 0.04
    reached = traj["learned"][0, grasp, :2]
    assert np.linalg.norm(reached - moved) < np.linalg.norm(reached - first)
    assert {"fig8_trajectory.png", "fig9_position.png"} <= {p.name for p in out.glob("*.png")}
    cli.main(["eval", str(out), "--episodes", "1"])  # restores the checkpoint, trains nothing
    report = json.loads((out / "eval.json").read_text())
    assert report["eval_episodes"] == 1 and report["grasp_dist_m"] < 0.04
    # without physics the episodes are deterministic: eval repeats the summary's policies, the
    # kept one (the run's result: the pre-trained actors or, by check_last, the once-updated
    # ones) by default and the last iterate with --policy final
    assert summary["kept_iteration_per_seed"][0] in (0, 1)
    assert report["policy"] == "kept" and report["return"] == pytest.approx(summary["return"])
    chosen = "final_iterate" if summary["kept_iteration_per_seed"][0] else "pretrained_eval"
    assert summary["return"] == pytest.approx(summary[chosen]["return"])
    cli.main(["eval", str(out), "--episodes", "1", "--policy", "final", "--with-pretrained"])
    final = json.loads((out / "eval.json").read_text())
    assert final["return"] == pytest.approx(summary["final_iterate"]["return"])
    # a run trained on MJX-Warp (a GPU's env.impl=auto), evaluated where warp-lang is missing:
    # refused with the way out, then evaluated on MJX-JAX by --impl jax
    config = json.loads((out / "config.json").read_text())
    assert config["env"]["impl"] == "jax"  # resolved on this CPU, not "auto"
    (out / "config.json").write_text(
        json.dumps({**config, "env": {**config["env"], "impl": "warp"}})
    )
    if not warp_installed():
        with pytest.raises(SystemExit, match=r"trained on MJX-Warp .* --impl jax"):
            cli.main(["eval", str(out), "--episodes", "1"])
    cli.main(["eval", str(out), "--episodes", "1", "--impl", "jax", "--out", "eval_jax.json"])
    on_jax = json.loads((out / "eval_jax.json").read_text())
    assert on_jax["impl"] == "jax" and on_jax["return"] == pytest.approx(report["return"])
    assert final["pretrained"]["return"] == pytest.approx(summary["pretrained_eval"]["return"])
