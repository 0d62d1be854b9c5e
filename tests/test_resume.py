"""A via-point run killed with SIGKILL mid-way and resumed ends bit-identical to an unbroken one."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SETS = [
    "seeds=2",
    "pretrain_iters=300",
    "goal_copies=1",
    "train.num_envs=4",
    "train.iterations=4",
    "train.iterations_per_chunk=1",
    "train.sub_updates=2",
    "train.meta_updates=2",
    "train.actor_delay=1",
    "train.sub_buffer=2000",
    "train.meta_buffer=200",
]
ARGS = ["viapoint", *[a for s in SETS for a in ("--set", s)]]
ENV = {**os.environ, "JAX_PLATFORMS": "cpu"}


def train(*args: str) -> None:
    cmd = [sys.executable, "experiments/train.py", *args]
    subprocess.run(cmd, cwd=ROOT, env=ENV, check=True, timeout=600, capture_output=True)


def test_sigkill_then_resume_is_bit_identical(tmp_path):
    full, broken = tmp_path / "full", tmp_path / "broken"
    train(*ARGS, "--out", str(full))
    proc = subprocess.Popen(
        [sys.executable, "experiments/train.py", *ARGS, "--out", str(broken)],
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    step = broken / "checkpoints" / "hrl" / "2"  # orbax renames a step dir into place when done
    deadline = time.time() + 600
    while not step.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (broken / "summary.json").exists()
    train("--resume", str(broken))
    a, b = np.load(full / "trajectories.npz"), np.load(broken / "trajectories.npz")
    for key in a.files:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert (full / "metrics.csv").read_text() == (broken / "metrics.csv").read_text()
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (full, broken))
    assert sa["hrl"]["via1_dist_m"] == sb["hrl"]["via1_dist_m"]


def test_resume_refuses_a_run_with_another_config(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"experiment": "viapoint", "overrides": []}))
    (run / "config.json").write_text(json.dumps({"seeds": 99}))
    with pytest.raises(subprocess.CalledProcessError) as err:
        train("--resume", str(run))
    assert b"differs from this config" in err.value.stderr
