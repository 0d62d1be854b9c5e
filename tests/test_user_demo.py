"""``hdmpjax train EXP --demo FILE``: a user's demonstration becomes the experiment's task.

The adapters must give back the shipped tasks exactly when handed the shipped demos, refuse a
bad demo with a line naming the file and the problem before anything is written, and a
``--demo`` run must keep using its own copy of the demo (resume, plot, eval).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hdmpjax import cli, registry
from hdmpjax.demo import DemoError, from_arrays, save_demo, ur3_demos
from hdmpjax.demo.rtde import save_rtde_csv
from hdmpjax.demo.user import load_any, pickplace_demo, reach_demo
from hdmpjax.training.pickplace import demonstration


def _case1(path):
    demo = ur3_demos.pick_and_place(tuple(ur3_demos.OBJECT_CASE1), yaw=ur3_demos.CASE1_YAW)
    save_demo(demo, path)
    return demo


def test_the_shipped_pickplace_demo_gives_back_the_shipped_task(tmp_path):
    _case1(tmp_path / "case1.csv")
    _, cfg = registry.load("pickplace")
    sized, array = pickplace_demo(cfg, load_any(tmp_path / "case1.csv"), "case1.csv")
    assert sized.task == cfg.task  # grasp 450, release 1125, option ends found from the gripper
    np.testing.assert_allclose(array, demonstration(cfg), atol=1e-9)


def test_the_shipped_reach_demo_gives_back_the_shipped_task(tmp_path):
    demo = ur3_demos.detour_reach(0)
    save_demo(demo, tmp_path / "detour.npz")
    _, cfg = registry.load("improve")
    sized, out = reach_demo(cfg, load_any(tmp_path / "detour.npz"), "detour.npz")
    assert sized.task == cfg.task
    np.testing.assert_allclose(out.position, demo.position, atol=1e-9)


def test_a_slower_demo_sizes_the_task_to_its_duration(tmp_path):
    demo = ur3_demos.detour_reach(0)
    slow = from_arrays(2 * demo.time, demo.position, demo.orientation, demo.gripper)
    save_demo(slow, tmp_path / "slow.csv")
    _, cfg = registry.load("improve")
    sized, out = reach_demo(cfg, load_any(tmp_path / "slow.csv"), "slow.csv")
    assert sized.task.num_steps == 800 and sized.task.segment_ends == (250, 550, 800)
    assert out.num_samples == 801


def _refused(tmp_path, exp, demo_path, match, extra=()):
    out = tmp_path / "run"
    args = ["train", exp, "--demo", str(demo_path), "--out", str(out), *extra]
    with pytest.raises(SystemExit, match=match):
        cli.main(args)
    assert not out.exists()  # refused before anything was written


def test_bad_demos_are_refused_by_name_before_anything_is_written(tmp_path):
    demo = ur3_demos.detour_reach(0)
    fast = from_arrays(demo.time / 10, demo.position, demo.orientation, demo.gripper)
    save_demo(fast, tmp_path / "fast.csv")
    _refused(tmp_path, "improve", tmp_path / "fast.csv", r"fast.csv: the TCP moves at .* m/s")
    far = from_arrays(demo.time, demo.position + [0.6, 0.0, 0.0], demo.orientation, demo.gripper)
    save_demo(far, tmp_path / "far.csv")
    _refused(tmp_path, "improve", tmp_path / "far.csv", r"far.csv: the pose at row 0 .* reach")
    save_demo(demo, tmp_path / "reach.csv")  # its gripper never closes: no grasp to learn
    _refused(tmp_path, "pickplace", tmp_path / "reach.csv", "must start open and close once")
    _case1(tmp_path / "case1.csv")
    moved = ["--set", "env.object_pos=[0.3,-0.1,0.04]"]
    _refused(tmp_path, "pickplace", tmp_path / "case1.csv", r"10.0 cm from the object", moved)
    (tmp_path / "nan.csv").write_text("t,x,y,z\n0,0,0,0\n1,nan,0,0\n2,0,0,0\n3,0,0,0\n4,0,0,0\n")
    _refused(tmp_path, "viapoint", tmp_path / "nan.csv", r"nan.csv: .*'x' is not finite")
    _refused(tmp_path, "viapoint", tmp_path / "none.csv", "none.csv: no such file")


def test_real_robot_chain_rtde_fit_train_render_export(tmp_path, capsys):
    """record (RTDE, made from the UR3 model) -> fit -> train improve --demo -> resume on the
    run's copy of the demo (the recording deleted) -> export -> render, on CPU with a tiny
    budget and the DMP's output as the TCP (physics=False); an altered copy is refused."""
    demo = ur3_demos.detour_reach(0)
    recording = tmp_path / "recording.csv"
    save_rtde_csv(demo, recording)
    cli.main(["fit", str(recording)])
    assert json.loads(capsys.readouterr().out)["rmse_m"] < 1e-3
    out = tmp_path / "run"
    sets = ["physics=False", "seeds=1", "pretrain_iters=300", "train.num_envs=2",
            "train.iterations=2", "train.iterations_per_chunk=1",
            "train.actor_delay=1"]  # fmt: skip
    cli.main(["train", "improve", "--demo", str(recording), "--out", str(out),
              *sum((["--set", s] for s in sets), [])])  # fmt: skip
    assert (out / "fig5_improve.png").exists()
    record = json.loads((out / "run.json").read_text())["demo"]
    assert (out / "demo.csv").read_bytes() == recording.read_bytes()  # the run's own copy
    trajectories = np.load(out / "trajectories.npz")
    np.testing.assert_allclose(trajectories["demo"][[0, -1]], demo.position[[0, -1]], atol=1e-6)
    recording.unlink()  # --resume rebuilds config and demo from the copy
    cli.main(["train", "--resume", str(out)])
    assert json.loads((out / "run.json").read_text())["demo"] == record
    cli.main(["export", str(out), "--out", str(tmp_path / "servoL.csv")])
    exported = load_any(tmp_path / "servoL.csv")
    assert exported.num_samples == 401 and abs(exported.dt - 0.008) < 1e-9
    np.testing.assert_allclose(exported.orientation[0], demo.orientation[0], atol=1e-6)
    # render in its own process: the GL backend must be chosen before mujoco is imported
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    cmd = [sys.executable, "-m", "hdmpjax", "render", str(out), "--max-steps", "20",
           "--width", "64", "--height", "48"]  # fmt: skip
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if proc.returncode and "ffmpeg" in proc.stderr and not os.environ.get("HDMPJAX_REQUIRE_RENDER"):
        pytest.skip("no ffmpeg for the MP4 (the render extra)")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (out / "render.mp4").stat().st_size > 0
    copy = out / "demo.csv"
    copy.write_text(copy.read_text().replace("0.28", "0.29", 1))
    with pytest.raises(SystemExit, match="is not the demo the run was trained on"):
        cli.main(["train", "--resume", str(out)])


def test_load_any_reads_rtde_and_names_a_binary_file(tmp_path):
    demo = ur3_demos.detour_reach(0)
    save_rtde_csv(demo, tmp_path / "r.csv")
    assert load_any(tmp_path / "r.csv").num_samples == demo.num_samples
    (tmp_path / "b.csv").write_bytes(bytes(range(256)))
    with pytest.raises(DemoError, match="b.csv"):
        load_any(tmp_path / "b.csv")
