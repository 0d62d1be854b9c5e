"""The benchmark scripts at tiny sizes: ``hdmpjax bench``'s DMP rows with their accuracy, the
pre-training bench's rows, the pick-and-place training bench's variants (speed itself is
measured by the scripts, never asserted here)."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_bench_writes_rollout_fit_and_reference_rows_with_their_errors(tmp_path):
    out = tmp_path / "bench.json"
    cmd = [sys.executable, "experiments/benchmark.py", "--batches", "1", "4", "--out", str(out)]
    subprocess.run(cmd, cwd=ROOT, check=True, timeout=600, capture_output=True, text=True)
    results = json.loads(out.read_text())["results"]
    kinds = {(r["bench"], r.get("forcing"), r.get("integrator")) for r in results}
    assert kinds == {
        ("numpy_reference", None, None),
        ("dmp_rollout", "rbf50", "euler"),
        ("dmp_rollout", "rbf50", "rk4"),
        ("dmp_rollout", "mlp3x32", "euler"),
        ("dmp_fit", None, None),
    }
    for r in results:
        assert r["run_s"] > 0 and (r.get("rollouts_per_s") or r.get("fits_per_s")) > 0
    rk4 = next(r for r in results if r.get("integrator") == "rk4")
    euler = next(r for r in results if r.get("integrator") == "euler" and r["forcing"] == "rbf50")
    assert rk4["error_m"]["demo_step"] < 1e-4 and rk4["error_m"]["1ms"] < 1e-4  # any step
    assert euler["error_m"]["demo_step"] < 1e-6 < 1e-4 < euler["error_m"]["1ms"]  # its own only


def test_pretrain_bench_times_both_schedules_and_they_fit_alike(tmp_path):
    """``experiments/bench_pretrain.py`` at 20 steps: a row per variant with its times, and the
    one-loop pre-training ends at the two-loop one's losses (the same fits, one loop)."""
    out = tmp_path / "pretrain.json"
    cmd = [sys.executable, "experiments/bench_pretrain.py", "--out", str(out), "--iters", "20"]
    cmd += ["--repeats", "1", "--variants", "two_loops", "one_loop", "--set", "seeds=2"]
    subprocess.run(cmd, cwd=ROOT, check=True, timeout=600, capture_output=True, text=True)
    two, one = json.loads(out.read_text())["results"]
    assert (two["variant"], one["variant"]) == ("two_loops", "one_loop")
    for row in (two, one):
        assert row["run_s"] > 0 and row["us_per_step"] > 0 and len(row["sub_loss"]) == 2
    for name in ("sub_loss", "meta_loss"):
        assert np.allclose(one[name], two[name], rtol=1e-5), name
    bad = [sys.executable, "experiments/bench_pretrain.py", "--out", str(out), "--variants", "x"]
    refused = subprocess.run(bad, check=False, cwd=ROOT, capture_output=True, text=True)
    assert refused.returncode != 0 and "unknown variant 'x'" in refused.stderr


def test_training_bench_holds_an_iteration_at_every_batch():
    """``bench_train.config``: the fused-vs-loop rows' buffer takes one iteration's transitions
    at the GPU batches too (1024 and 4096 episodes of 400 steps), the default where it already
    does."""
    sys.path.insert(0, str(ROOT / "experiments"))
    import bench_train

    small, large = bench_train.config(8), bench_train.config(4096)
    assert small.train.sub_buffer == 200_000 and small.train.num_envs == 8
    for b in (1024, 4096):
        cfg = bench_train.config(b)
        assert cfg.train.sub_buffer >= b * cfg.task.num_steps and cfg.train.num_envs == b
    assert large.train.sub_buffer == 4096 * 400


def test_pickplace_train_bench_variants_change_only_what_they_name():
    """``bench_pickplace_train.config``: each variant's config differs from ``full`` where its
    name says (``short_solver``: the solver's 3 and line search's 4 iterations;
    ``two_substeps``: a 4 ms physics step) and nowhere else that shapes the physics; ``+``
    joins variants; an unknown variant is refused by name, alone or joined."""
    sys.path.insert(0, str(ROOT / "experiments"))
    import bench_pickplace_train as bench

    full = bench.config(8, "full")
    short = bench.config(8, "short_solver")
    assert (full.env.solver_iterations, full.env.ls_iterations) == (0, 0)  # the MJCF's 5 / 8
    assert (short.env.solver_iterations, short.env.ls_iterations) == (3, 4)
    assert dataclasses.replace(short.env, solver_iterations=0, ls_iterations=0) == full.env
    assert short.train == full.train and short.physics and not bench.config(8, "no_physics").physics
    assert bench.config(8, "bf16_networks").sub.network_dtype == "bfloat16"
    halved = bench.config(8, "two_substeps")
    assert (
        halved.env.timestep == 0.004 and dataclasses.replace(halved.env, timestep=0.0) == full.env
    )
    joined = bench.config(8, "no_physics+bf16_networks")
    assert not joined.physics and joined.meta.network_dtype == "bfloat16"
    assert joined.env == full.env and joined.train == full.train
    with pytest.raises(SystemExit, match="unknown variant 'fast'"):
        bench.config(8, "fast")
    with pytest.raises(SystemExit, match="unknown variant 'fast'"):
        bench.config(8, "no_physics+fast")


def test_physics_bench_variants_step_mjx_jax_unless_they_name_warp():
    """``physics_variants.parse_variant`` (``bench_physics.py``'s ``--variant``): a variant's
    backend is MJX-JAX, not the device's ``auto`` choice, so that its rows beside an
    ``impl=warp`` one compare the two backends."""
    sys.path.insert(0, str(ROOT / "experiments"))
    import physics_variants

    keys, precision, disable = physics_variants.parse_variant("max_contact_points=16")
    assert keys == {"impl": "jax", "max_contact_points": 16} and precision == "highest"
    assert physics_variants.parse_variant("impl=warp,timestep=0.004")[0] == {
        "impl": "warp",
        "timestep": 0.004,
    }
    with pytest.raises(SystemExit, match="variant key 'fast' is not"):
        physics_variants.parse_variant("fast=1")


def test_training_bench_loop_steps_the_trainers_agent():
    """``bench_train.loop_step``: the Python loop's control step takes the trainer's per-option
    noise scales and keeps every lane's carry (abstractly evaluated: the shapes, no physics run;
    the loop once fell out of step with the agent's ``(B, K + 1)`` scales on the GPU)."""
    sys.path.insert(0, str(ROOT / "experiments"))
    import bench_train

    cfg, demo, agent, init, _ = bench_train._setup(2)
    states = jax.eval_shape(init, jax.random.split(jax.random.PRNGKey(0), 1))[0]
    agent_state = jax.tree_util.tree_map(
        lambda x: jax.ShapeDtypeStruct(x.shape[1:], x.dtype), states.agent
    )
    start, step, scales, x0 = bench_train.loop_step(cfg, demo, agent, 2)
    assert scales.shape == (3, len(agent.config.segment_ends) + 1)
    carry = jax.eval_shape(start, x0, jax.random.split(jax.random.PRNGKey(1), 3))
    row = tuple(np.asarray(r)[0] for r in agent.schedule())
    after, _ = jax.eval_shape(step, agent_state, carry, row, scales)
    assert jax.tree_util.tree_map(lambda a: a.shape, after) == jax.tree_util.tree_map(
        lambda a: a.shape, carry
    )
