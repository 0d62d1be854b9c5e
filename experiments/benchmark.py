"""Speed of hdmpjax's compiled parts, compile time apart from run time.

``python experiments/benchmark.py [--out runs/bench.json] [--batches 1 64 1024]``

* ``dmp``: one 201-step, 3-D DMP rollout (normalised RBFs, 50 basis functions, with the
  step-exact Euler fit and the any-step RK4 fit; and the 3 x 32 MLP forcing term, Euler) per
  (goal, duration), ``jit(vmap(rollout))`` over a batch; rollouts/s and the reproduction error of
  the demo (``error_m``, at the demo's goal and duration, at the demo's step and at 1 ms).
* ``dmp_fit``: RBF fits of a batch of demos in one compiled call; fits/s.
* ``numpy_reference``: the Euler integrator as a plain NumPy loop, one rollout at a time (what a
  user of today's DMP libraries gets), measured in the same run as the baseline.

Timing follows mjx's testspeed: compile with ``jit(f).lower(...).compile()``, then the minimum over
repeats of ``block_until_ready``. Results go to stdout and, with ``--out``, to JSON with the device
and versions.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hdmpjax import dmp
from hdmpjax.demo.generators import poor_detour
from hdmpjax.rl.regression import fit_mlp

DT = 1.0 / 125.0


def timed(fn, *args, repeats: int = 10) -> tuple[float, float]:
    """(compile seconds, best run seconds) of ``jit(fn)(*args)``."""
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(compiled(*args))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        best = min(best, time.perf_counter() - t0)
    return compile_s, best


def bench_dmp(batches: list[int]) -> list[dict]:
    demo = poor_detour(0).position
    num_steps = demo.shape[0] - 1
    system = dmp.DMPSystem()
    euler = dmp.fit_rbf(system, demo, DT, num_basis=50, integrator="euler")
    rk4 = dmp.fit_rbf(system, demo, DT, num_basis=50, integrator="rk4")
    net, _ = jax.jit(lambda k: fit_mlp(k, system, demo, DT, num_iters=2000))(jax.random.PRNGKey(0))
    net_error = dmp.rmse(
        dmp.rollout_task(system, net.task, net.forcing, num_steps, DT, "euler"), demo
    )
    rows = []
    models = (("rbf50", euler, "euler"), ("rbf50", rk4, "rk4"), ("mlp3x32", net, "euler"))
    for name, model, integrator in models:
        if name == "rbf50":
            error = {"demo_step": dmp.reproduction_rmse(system, model, demo, DT, DT),
                     "1ms": dmp.reproduction_rmse(system, model, demo, DT, 1e-3)}  # fmt: skip
        else:
            error = {"demo_step": net_error}

        def rollouts(goals, taus, model=model, integrator=integrator):
            one = lambda g, tau: dmp.rollout_task(  # noqa: E731
                system, model.task.replace(g=g, tau=tau), model.forcing, num_steps, DT, integrator
            )
            return jax.vmap(one)(goals, taus)

        for batch in batches:
            key_goal, key_tau = jax.random.split(jax.random.PRNGKey(batch))
            goals = model.task.g[None] + 0.05 * jax.random.normal(key_goal, (batch, 3))
            # Each rollout gets its own duration, so its phases (and forcing terms) differ: with
            # a shared tau XLA would compute f(s_n) once for the whole batch.
            taus = model.task.tau * jax.random.uniform(key_tau, (batch,), minval=0.8, maxval=1.2)
            compile_s, run_s = timed(rollouts, goals, taus)
            rows.append(
                dict(
                    bench="dmp_rollout",
                    forcing=name,
                    integrator=integrator,
                    error_m=error,
                    batch=batch,
                    steps=num_steps,
                    compile_s=round(compile_s, 3),
                    run_s=run_s,
                    rollouts_per_s=batch / run_s,
                )
            )
            print(json.dumps(rows[-1]), flush=True)
    return rows


def bench_fit(batches: list[int]) -> list[dict]:
    """RBF fits (50 basis functions) of a batch of demonstrations in one compiled call
    (``dmp.fit_rbf_batch``): the detour demo moved and stretched per batch member."""
    demo = np.asarray(poor_detour(0).position)
    system = dmp.DMPSystem()
    rows = []
    for batch in batches:
        rng = np.random.default_rng(batch)
        demos = demo[None] * rng.uniform(0.8, 1.2, (batch, 1, 3)) + rng.normal(
            0, 0.05, (batch, 1, 3)
        )
        fit = lambda p: dmp.fit_rbf_batch(system, p, DT, num_basis=50).weights  # noqa: E731
        compile_s, run_s = timed(fit, jnp.asarray(demos, jnp.float32))
        row = dict(bench="dmp_fit", batch=batch, samples=demo.shape[0], run_s=run_s)
        rows.append({**row, "compile_s": round(compile_s, 3), "fits_per_s": batch / run_s})
        print(json.dumps(rows[-1]), flush=True)
    return rows


def bench_numpy_reference(repeats: int = 20) -> dict:
    """One rollout of the same RBF DMP in a plain NumPy loop (the baseline)."""
    demo = poor_detour(0).position
    system = dmp.DMPSystem()
    rbf = dmp.fit_rbf(system, demo, DT, num_basis=50, integrator="euler")
    c, h = np.asarray(rbf.basis.centres), np.asarray(rbf.basis.widths)
    w, x0, g = np.asarray(rbf.weights), np.asarray(rbf.task.x0), np.asarray(rbf.task.g)
    tau, K, D, alpha = float(rbf.task.tau), system.K, system.D, system.alpha
    num_steps = demo.shape[0] - 1

    def rollout():
        x, v, s = x0.copy(), np.zeros(3), 1.0
        out = np.empty((num_steps + 1, 3))
        out[0] = x
        for n in range(num_steps):
            psi = np.exp(-h * (s - c) ** 2)
            f = w @ (s * psi / psi.sum())
            v = v + DT / tau * (K * (g - x) - D * v + (g - x0) * f)
            x = x + DT / tau * v
            s = s * np.exp(-alpha * DT / tau)
            out[n + 1] = x
        return out

    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        rollout()
        best = min(best, time.perf_counter() - t0)
    row = dict(
        bench="numpy_reference", batch=1, steps=num_steps, run_s=best, rollouts_per_s=1 / best
    )
    print(json.dumps(row), flush=True)
    return row


def environment() -> dict:
    import flax
    import optax

    return dict(
        device=jax.devices()[0].device_kind,
        backend=jax.default_backend(),
        jax=jax.__version__,
        flax=flax.__version__,
        optax=optax.__version__,
        numpy=np.__version__,
        python=platform.python_version(),
        cpu_count=__import__("os").cpu_count(),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024])
    parser.add_argument(
        "--train-batches",
        type=int,
        nargs="*",
        default=[],
        help="also time the whole UR3 training iteration, fused vs a Python loop (bench_train.py)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change the training rows' improve config (e.g. env.impl=warp)",
    )
    parser.add_argument("--skip-dmp", action="store_true")
    parser.add_argument(
        "--peers",
        action="store_true",
        help="also movement_primitives and pydmps on the same demo (bench_peers.py)",
    )
    args = parser.parse_args()
    env = environment()
    print(json.dumps(env), flush=True)
    rows = []
    if not args.skip_dmp:
        rows = [bench_numpy_reference(), *bench_dmp(args.batches), *bench_fit(args.batches)]
        ref = rows[0]["rollouts_per_s"]
        for row in rows[1:]:
            if "rollouts_per_s" in row:  # the fit rows have fits_per_s
                row["speedup_vs_numpy"] = row["rollouts_per_s"] / ref
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    if args.peers:
        from bench_peers import bench_peers

        rows += bench_peers(max(args.batches))

    def write(more: list[dict]) -> None:
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            results = {"environment": env, "overrides": args.set, "results": rows + more}
            args.out.write_text(json.dumps(results, indent=2))

    write([])
    if args.train_batches:
        from bench_train import bench_training

        rows += bench_training(args.train_batches, overrides=tuple(args.set), on_row=write)
    write([])
    if args.out:
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
