"""Pick-and-place (paper V-C): the 7-D option variables, eq. 7 term by term, a tiny MJX run."""

import json
import os
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest

from hdmpjax import cli
from hdmpjax.geometry import quat_to_vector, vector_to_quat
from hdmpjax.tasks.pickplace import PickPlaceTask
from hdmpjax.training.pickplace import CASES, PickPlaceConfig, demonstration


def test_orientation_vector_round_trips_and_picks_the_w_positive_sign():
    rng = np.random.default_rng(0)
    q = rng.standard_normal((50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q = q[np.abs(q[:, 0]) > 0.2]  # float32 sqrt(1 - |v|^2) loses digits as w -> 0
    back = np.asarray(vector_to_quat(quat_to_vector(jnp.asarray(q))))
    np.testing.assert_allclose(back, q * np.sign(q[:, :1]), atol=1e-5)


@pytest.mark.parametrize("case", [1, 2])
def test_demo_has_seven_variables_and_grasps_and_releases_at_the_option_ends(case):
    task = PickPlaceTask()
    demo = demonstration(PickPlaceConfig(case=case))
    obj = np.asarray(CASES[case][0])
    np.testing.assert_allclose(demo[task.grasp_step, :2], obj[:2], atol=1e-6)  # over the object
    np.testing.assert_allclose(demo[task.release_step, :2], [0.34, 0.24], atol=1e-6)  # shelf
    assert demo.shape == (task.num_steps + 1, 7)
    assert demo[task.grasp_step, 6] == pytest.approx(1.0)  # closed at the grasp
    assert demo[task.release_step, 6] == pytest.approx(1.0)  # still closed at the release
    assert demo[-1, 6] == pytest.approx(0.0)  # open at the end
    assert demo[task.release_step - 1, 0] < demo[task.release_step, 0]  # enters along +x


def _terms(task, points, t, x, grasped):
    info = {"grasped": jnp.asarray(grasped)}
    return {k: float(v) for k, v in task.reward_terms(points, t, x, jnp.zeros(7), info).items()}


def test_reward_terms_fire_where_eq7_says():
    task = PickPlaceTask()
    assert task.length_unit == 0.01  # eq. 7's lengths in centimetres
    demo = demonstration(PickPlaceConfig())
    points = task.points(demo)
    off = jnp.asarray(demo[task.grasp_step]).at[0].add(0.03)
    at_grasp = _terms(task, points, task.grasp_step, off, 1.0)
    assert at_grasp["grasp"] == pytest.approx(-10 * 3.0, rel=1e-4)  # 10 per cm
    assert at_grasp["release"] == 0.0 and at_grasp["terminal"] == 0.0
    mid = (task.grasp_step + task.release_step) // 2
    dropped = _terms(task, points, mid, jnp.asarray(demo[mid]), 0.0)
    held = _terms(task, points, mid, jnp.asarray(demo[mid]), 1.0)
    assert dropped["hold"] == pytest.approx(-50 * task.dt) and held["hold"] == 0.0
    before = _terms(task, points, task.grasp_step - 10, jnp.asarray(demo[10]), 0.0)
    assert before["hold"] == 0.0  # G(t) counts only during the transport
    low = jnp.asarray(demo[task.release_step - 5]).at[2].add(-0.05)
    assert _terms(task, points, task.release_step - 5, low, 1.0)["height"] < 0.0
    tilted = jnp.asarray(demo[mid]).at[3].add(0.1)
    assert _terms(task, points, mid, tilted, 1.0)["orientation"] < held["orientation"]


def test_eq7_in_metres_is_the_same_episode_with_lengths_in_metres():
    """Each term in centimetres rescales to the metre one: distances by 1/100, the speed term by
    1/100^2, orientation (radians) and hold (time) unchanged."""
    cm, m = PickPlaceTask(), PickPlaceTask(length_unit=1.0)
    demo = demonstration(PickPlaceConfig())
    points = cm.points(demo)
    rng = np.random.default_rng(1)
    total_cm, total_m = {}, {}
    for t in (cm.grasp_step, cm.grasp_step + 100, cm.release_step - 5, cm.release_step, 1350):
        x = jnp.asarray(demo[t] + 0.01 * rng.standard_normal(7), jnp.float32)
        xd = jnp.asarray(0.2 * rng.standard_normal(7), jnp.float32)
        info = {"grasped": jnp.asarray(0.0)}
        for total, task in ((total_cm, cm), (total_m, m)):
            for k, v in task.reward_terms(points, t, x, xd, info).items():
                total[k] = total.get(k, 0.0) + float(v)
    assert total_cm["control"] == pytest.approx(1e4 * total_m["control"], rel=1e-4)
    assert total_cm["grasp"] == pytest.approx(100 * total_m["grasp"], rel=1e-4)
    assert total_cm["hold"] == pytest.approx(total_m["hold"], rel=1e-6)
    assert cm.eq7_in_metres(total_cm) == pytest.approx(sum(total_m.values()), rel=1e-4)


def _hdmpjax(*args: str) -> None:
    """``python -m hdmpjax ARGS`` in its own process at XLA's default -O2: at the suite's -O0
    (conftest) one MJX physics episode of 1350 steps ran for over 25 minutes on 2 cores."""
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    subprocess.run([sys.executable, "-m", "hdmpjax", *args], env=env, check=True, timeout=2400)


@pytest.mark.slow
def test_tiny_pickplace_run_in_mjx(tmp_path):
    """The whole pipeline on CPU: 7-D pre-training, one training iteration on the UR3 in MJX
    (1350 control steps of physics), the greedy evaluation, the summary and Figs. 8-11, then
    ``hdmpjax eval`` of the run. Slow (``make test-all``); ``make test`` covers MJX physics in
    tests/test_ur3_env.py and this pipeline without physics in tests/test_pickplace_case2.py."""
    out = tmp_path / "pp"
    _hdmpjax("train", "pickplace", "--out", str(out), *sum((["--set", s] for s in CPU), []))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["eval_episodes"] == 1 and summary["nonfinite_episodes"] == 0
    assert summary["learned_path_length_m"] > 0.5  # the arm moved through the task
    # one iteration: its greedy episode ran the pre-trained actors, which the result keeps
    assert summary["policy"] == "kept" and summary["kept_iteration_per_seed"] == [0]
    assert summary["return"] == pytest.approx(summary["pretrained_eval"]["return"], abs=1e-5)
    assert np.isfinite(summary["final_iterate"]["return"])
    names = {p.name for p in out.glob("*.png")}
    assert {"fig8_trajectory.png", "fig11_gripper.png", "curves_success_return.png"} <= names
    _hdmpjax("eval", str(out), "--episodes", "1")  # restores the checkpoint, trains nothing
    report = json.loads((out / "eval.json").read_text())
    assert report["eval_episodes"] == 1 and "hold" in report["reward_terms"]
    # 2000 pre-training steps give a rough 7-D reference (about 7 mm mean tracking error on CPU);
    # the demo itself is tracked to 0.18 mm (test_ur3_env); a broken controller is off by metres
    assert report["tracking_error_mean_m"] < 0.02


@pytest.mark.slow
def test_eval_physics_tracks_a_physics_free_runs_policy_with_the_ur3_in_mjx(tmp_path):
    """``hdmpjax eval RUN --physics``: a run trained without physics (the DMP's output is the
    pose, success unmeasured) has its policy tracked by the UR3 in MJX, with success measured
    and the pre-trained policy beside it on the same episode. Slow: the eval runs in its own
    process at XLA's default -O2 (at the suite's -O0 its MJX episode ran past 25 minutes)."""
    out = tmp_path / "pp"
    sets = sum((["--set", s] for s in [*CPU, "physics=False", "replay_check=False"]), [])
    cli.main(["train", "pickplace", "--out", str(out), *sets])
    summary = json.loads((out / "summary.json").read_text())
    assert np.isnan(summary["success_rate"]) and summary["tracking_error_max_m"] == 0.0
    _hdmpjax("eval", str(out), "--episodes", "1", "--physics", "--with-pretrained")
    report = json.loads((out / "eval_physics.json").read_text())
    assert report["physics"] and report["nonfinite_episodes"] == 0
    for measured in (report, report["pretrained"]):
        assert measured["success_rate"] in (0.0, 1.0)  # measured on MJX physics, not NaN
        assert 0.0 < measured["tracking_error_mean_m"] < 0.02  # the arm lags, and follows
    assert not (out / "eval.json").exists()  # the run's own evaluation files are left alone


def test_eval_of_a_folder_that_is_no_run_names_the_problem(tmp_path):
    with pytest.raises(SystemExit, match="is not a run directory: it has no run.json"):
        cli.main(["eval", str(tmp_path)])


CPU = [
    "seeds=1",
    "pretrain_iters=2000",
    "eval_episodes=1",
    "train.num_envs=1",
    "train.iterations=1",
    "train.iterations_per_chunk=1",
    "train.sub_updates=2",
    "train.meta_updates=2",
    "train.sub_buffer=2000",
    "train.time_limit_s=0",
]
