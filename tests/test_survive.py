"""Runs survive, by fault injection at tiny sizes, without training: refused runs
write nothing, one owner per run directory, atomic writes, checkpoint checksums, unwritable and
full ``--out``, ``--resume`` with ``--set``. The signal and resume-after-damage tests that train
a tiny via-point run are in tests/test_resume.py."""

import errno
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import jax.numpy as jnp
import matplotlib
import numpy as np
import pytest

from hdmpjax import cli, registry
from hdmpjax.overrides import apply_overrides, to_dict
from hdmpjax.training import checkpoint, rundir
from hdmpjax.training.logging import CSVLog
from hdmpjax.training.viapoint import ViaPointConfig

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SEEDS = ["seeds=1"]


def snapshot(directory: Path) -> dict:
    """Every file under ``directory`` with its bytes."""
    return {p.relative_to(directory): p.read_bytes() for p in directory.rglob("*") if p.is_file()}


def fake_run(directory: Path) -> Path:
    """A run directory as a started via-point run leaves it (no training needed to refuse)."""
    (directory / "checkpoints" / "hrl").mkdir(parents=True)
    (directory / "run.json").write_text(json.dumps({"experiment": "viapoint", "overrides": []}))
    (directory / "config.json").write_text(json.dumps({"seeds": 5}))
    (directory / "metrics.csv").write_text("iteration,agent,seed\n0,hrl,0\n")
    return directory


def test_a_refused_run_writes_nothing_in_an_existing_run_directory(tmp_path):
    run = fake_run(tmp_path / "run")
    before = snapshot(run)
    with pytest.raises(SystemExit, match="already holds a run"):
        cli.main(["train", "viapoint", "--set", "seeds=2", "--out", str(run)])
    assert snapshot(run) == before  # run.json, config.json untouched, no lock file, no probe


def test_a_live_owner_is_refused_with_its_pid_and_a_dead_ones_lock_taken_over(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from hdmpjax.training.rundir import RunLock; "
         f"RunLock({str(run)!r}).acquire(); print('locked', flush=True); time.sleep(120)"],
        cwd=ROOT, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(rundir.RunDirError, match=f"in use by process {holder.pid} on host"):
            rundir.RunLock(run).acquire()
        with pytest.raises(SystemExit, match=f"in use by process {holder.pid}"):
            cli.main(["train", "viapoint", "--out", str(run)])
        assert sorted(p.name for p in run.iterdir()) == ["run.lock"]  # no run.json written
        # a --resume of the live run (its config matches) is refused too, writing nothing
        (run / "run.json").write_text(json.dumps({"experiment": "viapoint", "overrides": SEEDS}))
        config = to_dict(apply_overrides(ViaPointConfig(), SEEDS))
        (run / "config.json").write_text(json.dumps(config))
        before = snapshot(run)
        with pytest.raises(SystemExit, match=f"in use by process {holder.pid}"):
            cli.main(["train", "--resume", str(run)])
        assert snapshot(run) == before
        for name in ("run.json", "config.json"):
            (run / name).unlink()
    finally:
        holder.kill()
        holder.wait()
    lock = rundir.RunLock(run).acquire()  # the holder is dead: its lock file is stale
    try:
        assert f"took over the stale lock {run / 'run.lock'} of process {holder.pid}" in (
            capsys.readouterr().err
        )
        assert json.loads((run / "run.lock").read_text())["pid"] == os.getpid()
        assert rundir.RunLock(run).acquire() is lock  # re-entrant in the owning process
    finally:
        lock.release()


def test_an_owner_that_exits_normally_leaves_no_owner_behind(tmp_path, capsys):
    """The lock file of a process that ended normally is empty: the next owner takes the lock
    without the note that the previous one was killed."""
    run = tmp_path / "run"
    run.mkdir()
    subprocess.run(
        [sys.executable, "-c", "from hdmpjax.training.rundir import RunLock; "
         f"RunLock({str(run)!r}).acquire()"], cwd=ROOT, check=True,
    )  # fmt: skip
    assert (run / "run.lock").read_text() == ""
    lock = rundir.RunLock(run).acquire()
    try:
        assert "stale" not in capsys.readouterr().err
        assert json.loads((run / "run.lock").read_text())["pid"] == os.getpid()
    finally:
        lock.release()
    assert (run / "run.lock").read_text() == ""


def _writers(tmp_path: Path):
    fig = plt.figure(figsize=(1, 1))
    log = CSVLog(tmp_path / "metrics.csv", tensorboard=False)
    yield (
        "json",
        tmp_path / "summary.json",
        lambda v: rundir.write_json(tmp_path / "summary.json", {"v": v}),
    )
    yield (
        "npz",
        tmp_path / "trajectories.npz",
        lambda v: rundir.savez(tmp_path / "trajectories.npz", x=np.full(1000, v)),
    )
    yield "csv", tmp_path / "metrics.csv", lambda v: log.write("hrl", v, {"m": np.ones((1, 1))})
    yield (
        "png",
        tmp_path / "fig.png",
        lambda v: rundir.savefig(fig, tmp_path / "fig.png", dpi=10 + v),
    )
    plt.close(fig)


def test_a_write_that_fails_midway_leaves_the_previous_version(tmp_path, monkeypatch):
    """Disk full at the flush (``os.fsync`` raises ENOSPC after the bytes were handed over):
    every run file keeps its previous content and no temporary file stays behind."""
    for name, path, write in _writers(tmp_path):
        write(1)
        before = path.read_bytes()
        real = os.fsync

        def full(fd):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        monkeypatch.setattr(os, "fsync", full)
        with pytest.raises(OSError, match="No space left"):
            write(2)
        monkeypatch.setattr(os, "fsync", real)
        assert path.read_bytes() == before, name
        assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")], name
        write(3)
        assert path.read_bytes() != before, name  # and the next write goes through


class Carry(NamedTuple):
    agent: dict
    key: jnp.ndarray


def _carry(scale: float) -> Carry:
    agent = {"w": jnp.arange(20_000, dtype=jnp.float32) * scale, "b": jnp.ones(3)}
    return Carry(agent, jnp.zeros(2, jnp.uint32))


def test_a_checkpoint_with_overwritten_bytes_or_nan_parameters_is_set_aside(tmp_path, capsys):
    d = tmp_path / "ckpt"
    for step in (1, 2, 3):
        checkpoint.save(d, step, _carry(step))
    # step 3: bytes overwritten in the largest array file (the restore itself succeeds)
    big = max((p for p in (d / "3").rglob("*") if p.is_file()), key=lambda p: p.stat().st_size)
    data = bytearray(big.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 16] = b"\x7f" * 16
    big.write_bytes(bytes(data))
    step, state = checkpoint.restored_step(d, _carry(0))
    assert step == 2 and np.array_equal(state.agent["w"], _carry(2).agent["w"])
    assert "checkpoint" in (err := capsys.readouterr().err) and "checksum mismatch" in err
    assert (d / "3.unreadable").is_dir() and not (d / "3").exists()
    # a NaN parameter saved as such (a checksum cannot catch it) is set aside too
    bad = _carry(4)._replace(agent={"w": jnp.full(20_000, jnp.nan), "b": jnp.ones(3)})
    checkpoint.save(d, 4, bad)
    assert checkpoint.restored_step(d, _carry(0))[0] == 2
    assert "non-finite parameters" in capsys.readouterr().err
    assert (d / "4.unreadable").is_dir()


def test_resume_removes_the_temporary_folders_of_killed_saves(tmp_path):
    d = tmp_path / "ckpt"
    checkpoint.save(d, 1, _carry(1))
    stale = d / "2.orbax-checkpoint-tmp-1734400000"
    (stale / "default").mkdir(parents=True)
    assert checkpoint.restored_step(d, _carry(0))[0] == 1
    assert not stale.exists()


def test_an_unwritable_out_is_one_line_naming_the_path_and_the_cause(tmp_path, monkeypatch):
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(SystemExit, match=f"^error: cannot use --out {afile}: it is not a dir"):
        cli.main(["train", "viapoint", "--out", str(afile)])
    run = tmp_path / "ro"

    def read_only(*args, **kwargs):  # a read-only mount (root ignores chmod, so patched)
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(run))

    monkeypatch.setattr(rundir.tempfile, "mkstemp", read_only)
    with pytest.raises(SystemExit, match=f"^error: cannot write to {run}: Read-only file system$"):
        cli.main(["train", "viapoint", "--out", str(run)])


def test_a_full_out_stops_before_pre_training_naming_the_bytes_per_checkpoint(
    tmp_path, monkeypatch, capsys
):
    class Usage(NamedTuple):
        total: int
        used: int
        free: int

    monkeypatch.setattr(rundir.shutil, "disk_usage", lambda path: Usage(10**6, 10**6, 1000))
    sets = ["seeds=1", "pretrain_iters=10", "goal_copies=1", "train.num_envs=2"]
    sets += ["train.sub_buffer=200", "train.meta_buffer=20"]
    run = tmp_path / "full"
    with pytest.raises(SystemExit) as err:
        cli.main(["train", "viapoint", *[a for s in sets for a in ("--set", s)], "--out", str(run)])
    message = str(err.value.code)
    assert message.startswith(f"error: cannot write to {run}: No space left on device: 1000 bytes")
    assert "bytes per checkpoint" in message and "\n" not in message
    assert "pre-trained" not in capsys.readouterr().out


def test_resume_with_set_is_refused_naming_the_keys(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"experiment": "viapoint", "overrides": []}))
    (run / "config.json").write_text(json.dumps(to_dict(registry.load("viapoint")[1])))
    before = snapshot(run)
    with pytest.raises(SystemExit, match=r"would change seeds: 5 -> 2 \(start a new --out"):
        cli.main(["train", "--resume", str(run), "--set", "train.iterations=7", "--set", "seeds=2"])
    assert snapshot(run) == before


def test_a_checkpoint_save_on_a_full_disk_is_one_oserror_and_the_old_steps_stay(
    tmp_path, monkeypatch
):
    """Orbax on a full disk raises ``RuntimeError: Event loop is closed`` from its threads; the
    save is raised as one ``OSError`` (ENOSPC, the step folder, the bytes a checkpoint needs),
    which ``hdmpjax train`` prints as one line; the steps saved before still restore."""
    d = tmp_path / "ckpt"
    checkpoint.save(d, 1, _carry(1))

    class Usage(NamedTuple):
        total: int
        used: int
        free: int

    def closed(self, *args, **kwargs):
        raise RuntimeError("Event loop is closed")

    monkeypatch.setattr(checkpoint.ocp.CheckpointManager, "save", closed)
    monkeypatch.setattr(rundir.shutil, "disk_usage", lambda path: Usage(10**6, 10**6, 0))
    with pytest.raises(OSError) as err:
        checkpoint.save(d, 2, _carry(2))
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(d / "2")
    line = rundir.describe(err.value, tmp_path)
    assert line == (
        f"cannot write to {d / '2'}: No space left on device (a checkpoint needs about "
        f"{checkpoint.nbytes(_carry(2))} bytes)"
    )
    monkeypatch.undo()
    assert checkpoint.restored_step(d, _carry(0))[0] == 1
