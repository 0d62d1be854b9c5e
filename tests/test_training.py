"""Checkpoints, config overrides, progress and time limits of the training loop (the via-point
run end to end through the CLI is tests/test_resume.py's)."""

import jax
import numpy as np
import pytest

from hdmpjax.overrides import ConfigError, apply_overrides, valid_keys
from hdmpjax.training import checkpoint, runner
from hdmpjax.training.viapoint import ViaPointConfig


def test_checkpoint_round_trip(tmp_path):
    tree = {"a": np.arange(6.0).reshape(2, 3), "b": {"c": np.array(7, np.int32)}}
    checkpoint.save(tmp_path / "ck", 3, tree)
    back = checkpoint.restore(tmp_path / "ck", tree)
    np.testing.assert_array_equal(back["a"], tree["a"])
    assert int(back["b"]["c"]) == 7


def test_checkpoints_keep_the_newest_steps_and_the_best_one(tmp_path):
    """One orbax manager keeps the newest ``keep`` steps and the best by greedy return; a NaN
    return never becomes the best."""
    tree = {"a": np.arange(3.0)}
    returns = {1: -5.0, 2: -1.0, 3: -4.0, 4: np.nan, 5: -3.0}
    with checkpoint.Checkpoints(tmp_path / "ck", keep=2) as saved:
        for step, value in returns.items():
            saved.save(step, {"a": tree["a"] + step}, value)
        assert saved.best_step() == 2
    kept = sorted(int(p.name) for p in (tmp_path / "ck").iterdir() if p.name.isdigit())
    assert kept == [2, 4, 5]
    assert checkpoint.best(tmp_path / "ck") == (2, -1.0)
    back = checkpoint.restore(tmp_path / "ck", tree, step=2)
    np.testing.assert_array_equal(back["a"], tree["a"] + 2)


def _truncate_arrays(step_dir):
    """Cuts every data file of a checkpoint step in half (a disk that filled up mid-write)."""
    files = [p for p in step_dir.rglob("*") if p.is_file() and p.stat().st_size > 64]
    assert files
    for p in files:
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])


def test_truncated_newest_checkpoint_falls_back_to_the_previous_one(tmp_path, capsys):
    tree = {"a": np.arange(6.0).reshape(2, 3), "b": np.array(7, np.int32)}
    checkpoint.save(tmp_path / "ck", 2, tree)
    checkpoint.save(tmp_path / "ck", 4, {"a": tree["a"] + 1, "b": np.array(8, np.int32)})
    _truncate_arrays(tmp_path / "ck" / "4")
    step, back = checkpoint.restored_step(tmp_path / "ck", tree)
    assert step == 2 and int(back["b"]) == 7
    assert "checkpoint" in capsys.readouterr().err and "4" in str(tmp_path / "ck" / "4")
    assert (tmp_path / "ck" / "4.unreadable").exists()  # out of the way of the next save
    checkpoint.save(tmp_path / "ck", 4, tree)  # the resumed run can write step 4 again
    assert checkpoint.latest_step(tmp_path / "ck") == 4


def test_checkpoint_of_another_structure_or_all_truncated_is_named(tmp_path):
    tree = {"a": np.arange(6.0).reshape(2, 3)}
    checkpoint.save(tmp_path / "ck", 1, tree)
    # another version's state (a field more, as the kept policy added): named, nothing set aside
    with pytest.raises(
        checkpoint.StructureMismatch, match="'z' \\(1 arrays\\) that the checkpoint lacks"
    ):
        checkpoint.restored_step(tmp_path / "ck", {"a": np.zeros((4, 4)), "z": np.zeros(2)})
    assert (tmp_path / "ck" / "1").is_dir()
    _truncate_arrays(tmp_path / "ck" / "1")
    with pytest.raises(checkpoint.CheckpointError, match="no readable checkpoint"):
        checkpoint.restore(tmp_path / "ck", tree)


def test_checkpoint_of_other_shapes_is_named_and_kept(tmp_path):
    """Same structure, other shapes (another config's buffers): orbax would hand back the saved
    arrays; restore names the leaf and neither falls back nor sets the step aside."""
    checkpoint.save(tmp_path / "ck", 1, {"a": np.zeros(3), "b": np.zeros(2)})
    with pytest.raises(
        checkpoint.ShapeMismatch, match=r"\['a'\] is float64\[3\] there and float64\[5\]"
    ):
        checkpoint.restored_step(tmp_path / "ck", {"a": np.zeros(5), "b": np.zeros(2)})
    assert (tmp_path / "ck" / "1").is_dir()


def test_missing_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        checkpoint.restore(tmp_path / "nothing", {"a": np.zeros(2)})


def test_unknown_override_key_lists_valid_keys():
    with pytest.raises(ConfigError, match="unknown config key 'train.iters'") as err:
        apply_overrides(ViaPointConfig(), ["train.iters=3"])
    assert "train.iterations" in str(err.value)


def test_override_values_out_of_range_are_named_before_anything_compiles():
    with pytest.raises(ConfigError, match=r"train.num_envs must be >= 1, got 0"):
        apply_overrides(ViaPointConfig(), ["train.num_envs=0"])
    with pytest.raises(ConfigError, match=r"train.final_noise must be in \[0, 1\], got 2.0"):
        apply_overrides(ViaPointConfig(), ["train.final_noise=2.0"])


def test_override_type_is_checked_and_coerced():
    cfg = apply_overrides(ViaPointConfig(), ["sub.actor_lr=1", "hierarchy.hierarchical=False"])
    assert cfg.sub.actor_lr == 1.0 and cfg.hierarchy.hierarchical is False
    with pytest.raises(ConfigError, match="train.num_envs must be int"):
        apply_overrides(ViaPointConfig(), ["train.num_envs=many"])
    with pytest.raises(ConfigError, match="key=value"):
        apply_overrides(ViaPointConfig(), ["seeds"])
    assert "task.via_steps" in valid_keys(ViaPointConfig())


def test_progress_is_a_bar_on_a_terminal_and_plain_lines_in_a_log():
    import io

    from hdmpjax.training.logging import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    tty, log = Terminal(), io.StringIO()
    for stream in (tty, log):
        progress = Progress(10, "hrl", stream)
        progress.update(5, {"success": 0.5})
        progress.update(10, {"success": 1.0})
    assert tty.getvalue().startswith("\r\033[K[hrl] |" + "#" * 12 + "." * 12 + "| it 5/10 ")
    assert tty.getvalue().count("\n") == 1 and "success=1" in tty.getvalue()
    lines = log.getvalue().splitlines()
    assert len(lines) == 2 and lines[0].startswith("[hrl] it 5/10 ") and "eta" in lines[0]
    assert "\r" not in log.getvalue() and "success=0.5" in lines[0]


def test_the_chunk_is_compiled_before_its_time_is_taken():
    """The time budget extrapolates chunk times, so the compile is done (and timed) apart: the
    jitted chunk comes back as an XLA executable that gives the same result."""
    chunk = jax.jit(lambda w: w * 2.0 + 1.0)
    executable, seconds = runner.compiled(chunk, np.ones(3, np.float32))
    assert not hasattr(executable, "lower") and seconds > 0.0
    np.testing.assert_allclose(executable(np.ones(3, np.float32)), 3.0)
    plain, _ = runner.compiled(len, [1, 2])
    assert plain is len  # a function that is not jitted is used as it is


def test_time_limit_skips_a_chunk_that_would_end_past_it(tmp_path, capsys, monkeypatch):
    """The budget counts from before pre-training and a chunk is not started when, by the last
    chunk's time, it would end late: on a clock where pre-training takes 1 s and each chunk 2 s,
    a 6 s budget runs two chunks (ending at 3 s and 5 s) and skips a third (it would end at 7 s).
    The states are real (checkpointed) arrays; only the runner's clock is simulated."""
    import dataclasses
    import types

    from hdmpjax.training.logging import CSVLog
    from hdmpjax.training.train import TrainConfig

    now = [0.0]
    monkeypatch.setattr(runner, "time", types.SimpleNamespace(time=lambda: now[0]))
    train = TrainConfig(iterations=10, iterations_per_chunk=1, time_limit_s=6.0)
    cfg = dataclasses.replace(ViaPointConfig(seeds=2), train=train)

    def init(keys):
        now[0] += 1.0
        return {"w": jax.numpy.zeros((2, 3))}, {}, np.zeros((2, 4, 3))

    def chunk(states):
        now[0] += 2.0
        return {"w": states["w"] + 1}, {"eval_return": np.zeros((2, 1))}

    log = CSVLog(tmp_path / "metrics.csv", tensorboard=False)
    states, _, _ = runner.train_chunks(cfg, tmp_path, "hrl", init, chunk, log, False, ())
    assert float(states["w"][0, 0]) == 2.0  # two chunks ran, not ten
    assert "stopped at iteration 2" in capsys.readouterr().out
    assert runner.over_budget(5.0, 1.0, 4.1) and not runner.over_budget(5.0, 1.0, 3.9)
    assert not runner.over_budget(0.0, 1e9, 1e9)  # 0: no limit


def test_checkpoints_every_few_chunks_and_always_the_last(tmp_path, capsys, monkeypatch):
    """``train.checkpoint_every=2`` with one-iteration chunks saves after chunks 2, 4, ... and
    after the chunk a run ends on: all 5 iterations done (steps 2, 4, 5), or a budget stopping
    it after 3 (steps 2, 3), so no trained chunk is lost to the cadence. ``beside`` runs once,
    in a thread, and is joined before ``train_chunks`` returns."""
    import dataclasses
    import threading
    import types

    from hdmpjax.training import checkpoint
    from hdmpjax.training.logging import CSVLog
    from hdmpjax.training.train import TrainConfig

    now = [0.0]
    monkeypatch.setattr(runner, "time", types.SimpleNamespace(time=lambda: now[0]))

    def init(keys):
        now[0] += 1.0
        return {"w": jax.numpy.zeros((2, 3))}, {}, np.zeros((2, 4, 3))

    def chunk(states):
        now[0] += 2.0
        return {"w": states["w"] + 1}, {"eval_return": -np.ones((2, 1))}

    for limit, steps in ((0.0, [2, 4, 5]), (8.0, [2, 3])):
        out = tmp_path / f"limit{limit:g}"
        out.mkdir()
        train = TrainConfig(
            iterations=5, iterations_per_chunk=1, checkpoint_every=2, time_limit_s=limit
        )
        cfg = dataclasses.replace(ViaPointConfig(seeds=2), train=train)
        seen = []

        def beside(like, seen=seen):
            seen.append((threading.current_thread() is threading.main_thread(), like["w"].shape))

        log = CSVLog(out / "metrics.csv", tensorboard=False)
        states, _, _ = runner.train_chunks(cfg, out, "hrl", init, chunk, log, False, (), beside)
        folder = out / "checkpoints" / "hrl"
        assert sorted(int(p.name) for p in folder.iterdir() if p.name.isdigit()) == steps
        assert checkpoint.latest_step(folder) == steps[-1] == float(states["w"][0, 0])
        assert seen == [(False, (2, 3))]  # once, off the main thread, with the states' shapes
    assert runner.Background(max, 2, 5).result() == 5
    with pytest.raises(ZeroDivisionError):  # a thread's error is raised where it is awaited
        runner.Background(lambda: 1 / 0).result()


def test_a_summary_says_how_many_iterations_moved_the_actors(capsys):
    """``iterations`` is what the carry trained (a budget can stop a run early), and
    ``actor_iterations`` those past ``train.actor_delay``; with none, the run says that its
    evaluated policy is the pre-trained one."""
    import types

    states = types.SimpleNamespace(iteration=jax.numpy.array([12, 12]))  # 2 seeds
    assert runner.trained_iterations(states, 5) == {"iterations": 12, "actor_iterations": 7}
    assert "never moved" not in capsys.readouterr().out
    early = types.SimpleNamespace(iteration=jax.numpy.array([10, 10]))
    assert runner.trained_iterations(early, 10)["actor_iterations"] == 0
    assert "the evaluated policy is the pre-trained one" in capsys.readouterr().out


def test_a_run_stopped_before_its_evaluation_still_plots_its_curves(tmp_path, capsys):
    """A run killed before ``summary.json`` (e.g. by a device call's time limit) keeps its
    metrics: ``plot_run`` draws the learning curves from ``metrics.csv`` alone."""

    from hdmpjax.commands import plot
    from hdmpjax.training.logging import CSVLog

    reach, pick = tmp_path / "reach", tmp_path / "pick"
    for run in (reach, pick):
        run.mkdir()
    ones = np.ones((2, 3))
    CSVLog(reach / "metrics.csv", False).write("P1", 0, {"goal_dist": ones, "path_length": ones})
    keys = ("success", "explore_success", "eval_return", "explore_return")
    CSVLog(pick / "metrics.csv", False).write("hrl", 0, {k: ones for k in keys})
    assert [p.name for p in plot.plot_run(reach)] == ["curves_goal_path.png"]
    assert [p.name for p in plot.plot_run(pick)] == ["curves_success_return.png"]
    assert (reach / "curves_goal_path.png").stat().st_size > 1000
    assert "no final evaluation" in capsys.readouterr().out
    with pytest.raises(FileNotFoundError, match="neither a summary.json nor a metrics.csv"):
        plot.plot_run(tmp_path)


def test_the_chunk_returns_the_state_it_takes_so_a_second_call_reuses_its_program():
    """Every leaf of the training state leaves a chunk with the shape, dtype and weak type it
    came in with: a ``jax.jit`` chunk called again on its own output is not traced and compiled
    a second time (a weak-typed ``-inf`` once made the second call of the fused benchmark a
    recompile, 84 s of its 98 on CPU)."""
    from hdmpjax.demo.generators import viapoint_line
    from hdmpjax.overrides import apply_overrides
    from hdmpjax.training.builder import make_run
    from hdmpjax.training.viapoint import ViaPointConfig

    tiny = ["seeds=1", "pretrain_iters=2", "goal_copies=1", "train.num_envs=2",
            "train.iterations=1", "train.sub_updates=2", "train.meta_updates=2"]  # fmt: skip
    _, init, chunk, _ = make_run(
        apply_overrides(ViaPointConfig(), tiny), viapoint_line(0).position, True
    )
    states = jax.eval_shape(init, jax.random.split(jax.random.PRNGKey(0), 1))[0]
    after = jax.eval_shape(chunk, states)[0]
    aval = lambda x: (x.shape, x.dtype, x.weak_type)  # noqa: E731
    assert jax.tree_util.tree_map(aval, after) == jax.tree_util.tree_map(aval, states)
