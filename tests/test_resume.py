"""The via-point experiment end to end through the CLI with a tiny budget: the unbroken run's
directory, and a run killed with SIGKILL or stopped by SIGTERM mid-way, or whose newest
checkpoint was damaged, that resumed ends bit-identical to the unbroken one."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np
import pytest

from hdmpjax.training import checkpoint

ROOT = Path(__file__).resolve().parents[1]
SETS = [
    "seeds=2",
    "pretrain_iters=4000",  # the pre-trained agent ends near the demo's end (below)
    "goal_copies=2",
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
CACHE = tempfile.mkdtemp(prefix="hdmpjax-resume-xla-cache-")
ENV = {
    **os.environ,
    "JAX_PLATFORMS": "cpu",
    # the runs share compiled executables (the same programs, so the same bits): the first
    # compiles, the broken and resumed ones load them
    "JAX_COMPILATION_CACHE_DIR": CACHE,
    "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0.5",
}


def train(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "hdmpjax", "train", *args]
    return subprocess.run(
        cmd, cwd=ROOT, env=ENV, check=True, timeout=600, capture_output=True, text=True
    )


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """The unbroken run every broken-and-resumed one must reproduce."""
    out = tmp_path_factory.mktemp("full") / "run"
    train(*ARGS, "--out", str(out))
    return out


def assert_same_run(a: Path, b: Path) -> None:
    ta, tb = np.load(a / "trajectories.npz"), np.load(b / "trajectories.npz")
    for key in ta.files:
        np.testing.assert_array_equal(ta[key], tb[key], err_msg=key)
    assert (a / "metrics.csv").read_text() == (b / "metrics.csv").read_text()
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for agent in ("hrl", "flat"):
        assert sa[agent]["via1_dist_m"] == sb[agent]["via1_dist_m"]
        assert sa[agent]["return"] == sb[agent]["return"]
    for agent in ("hrl", "flat"):
        best = checkpoint.best(a / "checkpoints" / agent)
        assert best is not None and best == checkpoint.best(b / "checkpoints" / agent)


def start(*args: str) -> subprocess.Popen:
    """``hdmpjax train *args`` in the background (``train``'s arguments)."""
    return subprocess.Popen(
        [sys.executable, "-m", "hdmpjax", "train", *args],
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for(proc: subprocess.Popen, path: Path) -> None:
    deadline = time.time() + 600
    while not path.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be stopped"


def test_run_directory_holds_config_metrics_checkpoints_and_summary(full):
    config = json.loads((full / "config.json").read_text())
    summary = json.loads((full / "summary.json").read_text())
    assert config["train"]["iterations"] == 4
    rows = list(csv.DictReader((full / "metrics.csv").open()))
    assert len(rows) == 2 * 4 * config["seeds"]  # two agents
    assert all(np.isfinite(float(r["eval_return"])) for r in rows)
    for agent in ("hrl", "flat"):
        assert len(summary[agent]["via1_dist_m"]) == config["seeds"]
        assert (full / "checkpoints" / agent / "4").is_dir()
    assert summary["environment"]["jax"] == jax.__version__


def test_checkpoints_keep_the_newest_and_the_best_by_greedy_return(full):
    train_cfg = json.loads((full / "config.json").read_text())["train"]
    rows = [r for r in csv.DictReader((full / "metrics.csv").open()) if r["agent"] == "hrl"]
    chunk = train_cfg["iterations_per_chunk"]
    ends = {}  # chunk end -> mean greedy return over seeds at that chunk's last iteration
    for r in rows:
        if (int(r["iteration"]) + 1) % chunk == 0:
            ends.setdefault(int(r["iteration"]) + 1, []).append(float(r["eval_return"]))
    top = max(np.mean(v) for v in ends.values())
    step, value = checkpoint.best(full / "checkpoints" / "hrl")
    # the best one, or one tied with it (the actors first move at the second iteration)
    assert np.mean(ends[step]) == pytest.approx(top, rel=1e-6)
    assert value == pytest.approx(top, rel=1e-4)  # the CSV: 6 digits
    folder = full / "checkpoints" / "hrl"
    kept = sorted(int(p.name) for p in folder.iterdir() if p.name.isdigit())
    newest = sorted(ends)[-train_cfg["keep_checkpoints"] :]
    assert kept == sorted(set(newest) | {step})


def test_seeds_differ_and_results_are_finite(full):
    d1 = np.asarray(json.loads((full / "summary.json").read_text())["hrl"]["via1_dist_m"])
    assert np.all(np.isfinite(d1)) and d1[0] != d1[1]


def test_pretrained_hrl_agent_reproduces_the_demo_before_rl(full):
    """4000 Adam steps make the option-wise DMPs end near the demo's via-step positions."""
    data = np.load(full / "trajectories.npz")
    err = np.linalg.norm(data["hrl_pretrained"][0] - data["demo"], axis=-1)
    assert err[-1] < 0.02  # the destination is the demo's end


def test_sigterm_then_sigkill_mid_resume_then_resume_is_bit_identical(tmp_path, full):
    """SIGTERM finishes and checkpoints the chunk in flight and exits 143; the resumed run is
    then killed with SIGKILL mid-way; resumed again, it ends bit-identical to the unbroken one."""
    broken = tmp_path / "broken"
    proc = start(*ARGS, "--out", str(broken))
    wait_for(proc, broken / "checkpoints" / "hrl" / "1")  # orbax renames a step dir when done
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 143, err
    assert "SIGTERM" in err and f"resume with: hdmpjax train --resume {broken}" in err
    assert "Traceback" not in err
    assert not (broken / "summary.json").exists()
    rows = list(csv.DictReader((broken / "metrics.csv").open()))
    for agent in ("hrl", "flat"):
        folder = broken / "checkpoints" / agent
        steps = (
            [int(p.name) for p in folder.iterdir() if p.name.isdigit()] if folder.exists() else []
        )
        logged = [int(r["iteration"]) for r in rows if r["agent"] == agent]
        # the chunk in flight at the signal was finished, logged and checkpointed: nothing lost
        assert max(logged, default=-1) + 1 == max(steps, default=0), agent
    proc = start("--resume", str(broken))
    wait_for(proc, broken / "checkpoints" / "flat" / "1")
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert not (broken / "summary.json").exists()
    train("--resume", str(broken))
    assert_same_run(full, broken)


def test_overwritten_checkpoint_bytes_fall_back_a_step_and_resume_identically(tmp_path, full):
    broken = tmp_path / "broken"
    shutil.copytree(full, broken)
    (broken / "summary.json").unlink()
    (broken / "trajectories.npz").unlink()
    step = broken / "checkpoints" / "flat" / "4"  # the last agent's final step: CSV order kept
    big = max((p for p in step.rglob("*") if p.is_file()), key=lambda p: p.stat().st_size)
    data = bytearray(big.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = bytes(range(64))
    big.write_bytes(bytes(data))
    done = train("--resume", str(broken))
    err = done.stderr
    assert f"checkpoint {step} unreadable" in err, err
    # the finished agent is neither pre-trained nor compiled again; the other one not pre-trained
    assert "[hrl] already trained (4 iterations): not compiled again" in done.stdout
    for agent in ("hrl", "flat"):
        assert f"[{agent}] pre-trained state restored" in done.stdout
    assert (step.parent / "4.unreadable").is_dir() and (step.parent / "4").is_dir()  # redone
    assert "took over the stale lock" not in err  # the run ended normally: no owner left
    assert_same_run(full, broken)


def test_resume_with_more_iterations_extends_a_finished_run_with_its_own_config(tmp_path, full):
    """``--resume RUN --set train.iterations=6`` trains a finished 4-iteration run on from its
    last checkpoint (no pre-training) and records the new budget; fewer iterations are refused.
    A config.json value today's default no longer has is kept, and a key added since gets its
    earlier value, recorded."""
    run = tmp_path / "run"
    shutil.copytree(full, run)
    config = json.loads((run / "config.json").read_text())
    config["goal_margin"] = 0.12  # today's default is 0.1
    del config["pretrain_lr_end"]  # a key added since
    (run / "config.json").write_text(json.dumps(config))
    done = train("--resume", str(run), "--set", "train.iterations=6")
    assert "train.iterations: 4 -> 6" in done.stdout
    assert "keys added to hdmpjax since the run was made" in done.stdout
    assert "pretrain_lr_end=None" in done.stdout
    assert "[hrl] pre-trained state restored" in done.stdout
    rows = list(csv.DictReader((run / "metrics.csv").open()))
    for agent in ("hrl", "flat"):
        its = sorted({int(r["iteration"]) for r in rows if r["agent"] == agent})
        assert its == list(range(6)), agent
        assert (run / "checkpoints" / agent / "6").is_dir()
    full_rows = list(csv.DictReader((full / "metrics.csv").open()))
    kept = [r for r in rows if int(r["iteration"]) < 4]
    assert sorted(map(str, kept)) == sorted(map(str, full_rows))  # the first 4 untouched
    after = json.loads((run / "config.json").read_text())
    assert after["train"]["iterations"] == 6
    assert after["goal_margin"] == 0.12 and after["pretrain_lr_end"] is None
    assert json.loads((run / "run.json").read_text())["overrides"][-1] == "train.iterations=6"
    with pytest.raises(subprocess.CalledProcessError) as err:
        train("--resume", str(run), "--set", "train.iterations=2")
    assert "a resume may extend a run, not shorten it" in err.value.stderr


def test_resume_refuses_a_damaged_config(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"experiment": "viapoint", "overrides": []}))
    (run / "config.json").write_text(json.dumps({"seeds": 99}))
    with pytest.raises(subprocess.CalledProcessError) as err:
        train("--resume", str(run))
    assert "cannot be read by this hdmpjax: it has no seed" in err.value.stderr
    assert json.loads((run / "config.json").read_text()) == {"seeds": 99}  # nothing written
