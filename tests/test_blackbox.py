"""The black-box baselines of pick-and-place (PI^BB, CMA-ES), without physics (fast, CPU)."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hdmpjax import cli
from hdmpjax.overrides import ConfigError, apply_overrides
from hdmpjax.rl import rbf_options
from hdmpjax.rl.blackbox import pibb_weights
from hdmpjax.training import rundir
from hdmpjax.training.blackbox import make_blackbox
from hdmpjax.training.blackbox_config import PickPlaceBlackBoxConfig
from hdmpjax.training.pickplace import demonstration

ROOT = Path(__file__).resolve().parents[1]
# num_basis=4: theta0's reference is 13 mm off the demo's grasp point, 6 mm off the destination
# (33 mm at most), so there is return to gain within a few iterations of 16 episodes. With 20
# RBFs and no physics theta0 is 0.3 mm from the demo and sits in the cones of eq. 7's point
# terms: every small step loses return there.
# (unscaled, one goal std, h 10: the settings the numbers below were measured with.)
SEARCH = ["physics=False", "blackbox.num_basis=4", "blackbox.weight_std=0.05",
          "blackbox.goal_std=0.005", "blackbox.goal_std_per_option=[]",
          "dmp.formulation=unscaled", "blackbox.eliteness=10", "train.num_envs=16",
          "train.iterations_per_chunk=5",
          "seeds=2"]  # fmt: skip


@pytest.mark.parametrize("num_basis, bound_m", [(10, 0.004), (20, 0.0005)])
def test_theta0_reproduces_the_demo(num_basis, bound_m):
    """The demo's RBF fit, integrated option by option as the agent does, follows the demo:
    measured max position error 2.5 mm (10 RBFs) and 0.26 mm (20), gripper 0.12 / 0.007."""
    cfg = apply_overrides(PickPlaceBlackBoxConfig(), ["physics=False"])
    demo = demonstration(cfg)
    opts = rbf_options.fit_options(
        cfg.dmp.system(), demo, cfg.task.dt, cfg.task.segment_ends, cfg.dmp.min_amplitude,
        num_basis, 0.01, 0.1,
    )  # fmt: skip
    assert opts.theta0.shape == (5 * 3 * (1 + num_basis),) == opts.scale.shape
    goals, _ = opts.unpack(opts.theta0)
    np.testing.assert_allclose(goals, demo[np.array(cfg.task.segment_ends)], atol=1e-6)
    points = cfg.task.points(demo)
    reward = lambda t, x, xd, info: cfg.task.reward_terms(points, t, x, xd, info)  # noqa: E731
    x0 = jnp.asarray(demo[0], jnp.float32)
    episode = jax.jit(lambda th: rbf_options.episode(opts, th, x0, jax.random.PRNGKey(0), reward))
    ep = episode(opts.theta0)
    error = np.linalg.norm(np.asarray(ep.references)[:, :3] - demo[:, :3], axis=-1)
    assert error.max() < bound_m
    assert np.abs(np.asarray(ep.references)[:, 3:6] - demo[:, 3:6]).max() < 1e-3
    np.testing.assert_array_equal(ep.positions, ep.references)  # no plant: measured = DMP
    assert ep.extrinsic.shape == (cfg.task.num_steps,)
    # a moved goal moves the option's end there (the DMP converges within the option)
    moved = episode(opts.theta0.at[2].add(0.02))
    assert abs(float(moved.references[cfg.task.segment_ends[0], 2] - demo[450, 2]) - 0.02) < 2e-3


def test_pibb_weights_follow_the_formula():
    returns = jnp.array([-3.0, -1.0, -2.0, jnp.nan])
    w = pibb_weights(returns, 10.0)
    expected = np.exp(10 * (np.array([-3.0, -1.0, -2.0, -3.0]) + 1.0) / 2.0)
    np.testing.assert_allclose(w, expected / expected.sum(), rtol=1e-5)


@pytest.mark.parametrize("method", ["pibb", "cmaes"])
def test_search_improves_the_greedy_return(method):
    """10 iterations of 16 episodes raise every seed's greedy return over theta0's: measured
    -45.3 -> -33.8..-36.7 (PI^BB) and -34.8..-35.9 (CMA-ES) on 3 seeds, eq. 7 in cm."""
    cfg = apply_overrides(PickPlaceBlackBoxConfig(), [*SEARCH, f"blackbox.method={method}"])
    _, opt, init, chunk, evaluate, _ = make_blackbox(cfg, demonstration(cfg))
    states, _, _ = init(jax.random.split(jax.random.PRNGKey(0), cfg.seeds))
    logged = []
    for _ in range(2):
        states, metrics = chunk(states)
        logged.append(np.asarray(metrics["eval_return"]))
    curve = np.concatenate(logged, axis=1)
    z = jax.vmap(opt.mean)(states.opt)
    keys = jax.random.split(jax.random.PRNGKey(1), cfg.seeds)[:, None]
    after = np.asarray(evaluate(z, keys).extrinsic.sum(-1))[:, 0]
    before = np.asarray(evaluate(jnp.zeros_like(z), keys).extrinsic.sum(-1))[:, 0]
    np.testing.assert_allclose(curve[:, 0], before, rtol=1e-5)  # iteration 0's greedy = theta0
    assert np.all(after - before > 0.1 * np.abs(before)), (before, after)  # measured 19-25 %
    sigma = np.asarray(jax.vmap(opt.sigma)(states.opt))
    if method == "pibb":
        np.testing.assert_allclose(sigma, 0.95**10, rtol=1e-5)


def test_config_is_checked():
    with pytest.raises(ConfigError, match="blackbox.method"):
        apply_overrides(PickPlaceBlackBoxConfig(), ["blackbox.method=sgd"])
    with pytest.raises(ConfigError, match="goal_std_per_option"):
        apply_overrides(PickPlaceBlackBoxConfig(), ["blackbox.goal_std_per_option=[0.01,-1]"])
    cfg = apply_overrides(PickPlaceBlackBoxConfig(), ["blackbox.goal_std_per_option=[0.01]"])
    with pytest.raises(ConfigError, match="one std per option"):
        make_blackbox(cfg, demonstration(cfg))


def test_goal_std_per_option_sets_the_goal_scales():
    cfg = apply_overrides(PickPlaceBlackBoxConfig(), ["physics=False"])
    demo = demonstration(cfg)
    stds = (0.002, 0.03, 0.03, 0.002, 0.002)
    opts = rbf_options.fit_options(
        cfg.dmp.system(), demo, cfg.task.dt, cfg.task.segment_ends, cfg.dmp.min_amplitude,
        4, stds, 0.02,
    )  # fmt: skip
    np.testing.assert_allclose(opts.scale[:15], np.repeat(stds, 3))


TINY = ["physics=False", "seeds=1", "eval_episodes=2", "train.num_envs=4", "train.iterations=2",
        "train.iterations_per_chunk=1", "blackbox.num_basis=4"]  # fmt: skip


def test_tiny_runs_write_summary_metrics_and_compare(tmp_path, capsys):
    """``hdmpjax train pickplace_pibb`` / ``pickplace_cmaes`` end to end, then plot_compare."""
    runs = []
    for method in ("pibb", "cmaes"):
        out = tmp_path / method
        cli.main(["train", f"pickplace_{method}", "--out", str(out),
                  *sum((["--set", s] for s in TINY), [])])  # fmt: skip
        summary = json.loads((out / "summary.json").read_text())
        assert summary["method"] == method and summary["iterations"] == 2
        assert summary["episodes_per_seed"] == 8 and summary["num_parameters"] == 75
        keys = ("return", "initial_return", "learned_path_length_m", "grasp_dist_m",
                "success_rate_per_seed", "reward_terms", "train_wall_s", "environment")  # fmt: skip
        assert all(key in summary for key in keys)
        assert len(summary["return_per_seed"]) == len(summary["initial_return_per_seed"]) == 1
        assert summary["theta0_reference_error_max_m"] < 0.05  # 4 RBFs: measured 33 mm
        assert np.isnan(summary["success_rate"])  # not measured without physics
        # ... but the mean's reference is played in C MuJoCo (4 RBFs: 33 mm off, not placed)
        assert summary["replay"]["seeds"] == 1 and len(summary["replay"]["placed_per_seed"]) == 1
        rows = list(csv.DictReader((out / "metrics.csv").open()))
        assert [r["agent"] for r in rows] == [method, method]
        walls = [float(r["train_wall_s"]) for r in rows]
        assert 0 < walls[0] < walls[1] <= summary["train_wall_s"]
        assert np.isfinite(float(rows[0]["eval_return"])) and "r_control" in rows[0]
        data = np.load(out / "trajectories.npz")
        assert data["learned"].shape == data["initial"].shape == (1, 1351, 7)
        assert (out / "fig8_trajectory.png").exists()
        runs.append(out)
    # an HRL pickplace run's layout: agent "hrl", no train_wall_s column (summary.json's instead)
    hrl = tmp_path / "hrl"
    hrl.mkdir()
    (hrl / "config.json").write_text(json.dumps({"train": {"num_envs": 3}}))
    (hrl / "summary.json").write_text(json.dumps({"return": -1.5, "train_wall_s": 40.0,
        "learned_path_length_m": 1.2, "success_rate": 0.5}))  # fmt: skip
    (hrl / "metrics.csv").write_text("iteration,agent,seed,eval_return,path_length,success\n"
        "0,hrl,0,-2,1.3,0\n0,hrl,1,-4,1.3,1\n1,hrl,0,-1,1.2,1\n1,hrl,1,-1,1.2,1\n")  # fmt: skip
    sys.path.insert(0, str(ROOT / "experiments"))
    import plot_compare

    (line,) = plot_compare.load(hrl)
    np.testing.assert_allclose(line["curves"]["eval_return"], [-3.0, -1.0])
    np.testing.assert_allclose(line["episodes"], [0, 3])
    np.testing.assert_allclose(line["wall"], [20.0, 40.0])
    capsys.readouterr()
    plot_compare.main([*map(str, runs), str(hrl), "--out", str(tmp_path / "compare.png")])
    table = capsys.readouterr().out
    assert "pibb (pibb)" in table and "cmaes (cmaes)" in table
    assert "| hrl (hrl) |  | -1.500 | 1.2000 | 0.50 | 6 | 40 |" in table
    assert (tmp_path / "compare.png").exists()


def test_eval_restores_a_searchs_mean_and_is_refused_while_the_run_is_owned(tmp_path, capsys):
    """``hdmpjax eval`` on a search's run: its checkpointed mean and theta0, on the episodes of
    the run's own final evaluation (seed + 10000), repeat the summary's returns; ``--out``
    writes another file and leaves eval.json as it was; a second
    process holding the run's lock (a training run) makes eval refuse, writing nothing."""
    out = tmp_path / "pibb"
    cli.main(["train", "pickplace_pibb", "--out", str(out),
              *sum((["--set", s] for s in TINY), [])])  # fmt: skip
    # done with its run, the train command gave up the lock (the process goes on)
    assert not rundir.RunLock.holds(out) and (out / "run.lock").read_text() == ""
    summary = json.loads((out / "summary.json").read_text())
    cli.main(["eval", str(out), "--episodes", "2", "--seed", "10000", "--with-pretrained"])
    report = json.loads((out / "eval.json").read_text())
    assert report["policy"] == "mean" and report["iteration"] == 2 and not report["physics"]
    np.testing.assert_allclose(report["return_per_seed"], summary["return_per_seed"], rtol=1e-5)
    np.testing.assert_allclose(
        report["pretrained"]["return_per_seed"], summary["initial_return_per_seed"], rtol=1e-5
    )
    with pytest.raises(SystemExit, match="a search's policy is its mean"):
        cli.main(["eval", str(out), "--episodes", "1", "--policy", "final"])
    with pytest.raises(SystemExit, match="--episodes must be >= 1, got 0"):
        cli.main(["eval", str(out), "--episodes", "0"])
    with pytest.raises(SystemExit, match="--out must name a .json file"):
        cli.main(["eval", str(out), "--episodes", "1", "--out", "seed7.txt"])
    with pytest.raises(SystemExit, match="no directory"):
        cli.main(["eval", str(out), "--episodes", "1", "--out", str(tmp_path / "no" / "a.json")])
    cli.main(["eval", str(out), "--episodes", "2", "--seed", "7", "--out", "seed7.json"])
    assert json.loads((out / "seed7.json").read_text())["seed"] == 7  # eval.json left alone:
    assert json.loads((out / "eval.json").read_text()) == report
    sys.path.insert(0, str(ROOT / "experiments" / "studies"))
    import merge_evals  # two parts on disjoint episodes: per-seed means, counts summed

    merge_evals.main(
        [str(out / "seed7.json"), str(out / "eval.json"), "--out", str(tmp_path / "m.json")]
    )
    merged = json.loads((tmp_path / "m.json").read_text())
    assert merged["seed"] == [7, 10000] and merged["eval_episodes"] == 2 * report["eval_episodes"]
    seed7 = json.loads((out / "seed7.json").read_text())
    np.testing.assert_allclose(merged["return_per_seed"], np.mean(
        [seed7["return_per_seed"], report["return_per_seed"]], axis=0), rtol=1e-6)  # fmt: skip
    with pytest.raises(SystemExit, match="share an episode seed"):
        merge_evals.main([str(out / "eval.json")] * 2 + ["--out", str(tmp_path / "n.json")])
    (out / "eval.json").unlink()
    rundir.RunLock(out).acquire().release()  # this process's train and eval held it
    holder = subprocess.Popen(  # holds out/run.lock as a training process does
        [sys.executable, "-c", "import fcntl, os, sys, time; fd = os.open(sys.argv[1], "
         "os.O_RDWR); fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB); print('held', flush=True);"
         " time.sleep(60)", str(out / "run.lock")], stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(SystemExit, match="is in use by process"):
            cli.main(["eval", str(out), "--episodes", "1"])
    finally:
        holder.kill()
        holder.wait()
    assert not (out / "eval.json").exists()
