"""hdmpjax's DMPs beside two DMP libraries a practitioner would try, on one demo, one process.

``python experiments/benchmark.py --peers`` (needs ``pip install movement_primitives==0.9.1
pydmps==0.2``; rows are skipped with a note where a library is missing).

Each library fits its own DMP (50 basis functions per dimension) to the same 3-D, 1.6 s detour
sampled at 125 Hz, then rolls it out one at a time at the demo's step and at 1 ms; the error is
the RMSE to the demo at its samples. hdmpjax runs its default continuous fit with RK4 (one fit for
every step), single and batched (``vmap`` over goals and durations), compile time apart.
"""

from __future__ import annotations

import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from hdmpjax import dmp

DT = 1.0 / 125.0
BASIS = 50


def detour(num: int = 201) -> np.ndarray:
    """A 1.6 s reach with a sideways and upward detour, at rest at both ends (125 Hz)."""
    u = np.linspace(0.0, 1.0, num)
    mj = 10 * u**3 - 15 * u**4 + 6 * u**5
    bump = np.sin(np.pi * mj)
    return np.stack([0.2 * mj, 0.1 * mj + 0.1 * bump, 0.05 * mj + 0.08 * bump**2], -1)


def _best_of(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _error(path: np.ndarray, demo: np.ndarray, every: int) -> float:
    return dmp.rmse(np.asarray(path)[::every][: len(demo)], demo)


def movement_primitives_rows(demo: np.ndarray) -> list[dict]:
    from movement_primitives.dmp import DMP

    t = np.arange(len(demo)) * DT
    rows = []
    for label, dt, every in (("demo_step", DT, 1), ("1ms", 1e-3, 8)):
        model = DMP(n_dims=3, execution_time=t[-1], dt=dt, n_weights_per_dim=BASIS)
        model.imitate(t, demo)
        model.configure(start_y=demo[0], goal_y=demo[-1])
        path = model.open_loop()[1]
        run_s = _best_of(model.open_loop, 5)
        rows.append(dict(step=label, error_m=_error(path, demo, every), run_s=run_s))
    return rows


def pydmps_rows(demo: np.ndarray) -> list[dict]:
    from pydmps.dmp_discrete import DMPs_discrete

    n = len(demo) - 1
    rows = []
    for label, steps, every in (("demo_step", n, 1), ("1ms", 8 * n, 8)):
        # pydmps runs on a unit time axis: dt is the fraction of the movement per step
        model = DMPs_discrete(n_dmps=3, n_bfs=BASIS, dt=1.0 / steps)
        model.imitate_path(y_des=demo.T)
        model.reset_state()
        path = np.concatenate([demo[:1], model.rollout(timesteps=steps)[0]])
        run_s = _best_of(lambda m=model, s=steps: (m.reset_state(), m.rollout(timesteps=s)), 5)
        rows.append(dict(step=label, error_m=_error(path, demo, every), run_s=run_s))
    return rows


def _hdmpjax_at(fitted, system, demo: np.ndarray, dt: float, every: int, batch: int):
    """(single row, batched row) of ``fitted`` rolled out at step ``dt``."""
    steps = (len(demo) - 1) * every
    single = jax.jit(lambda: fitted.rollout(system, steps, dt))
    path = jax.block_until_ready(single())
    one = dict(error_m=_error(path, demo, every),
               run_s=_best_of(lambda: jax.block_until_ready(single()), 20))  # fmt: skip

    def many(goals, taus):
        moved = lambda g, tau: fitted.replace(task=fitted.task.replace(g=g, tau=tau))  # noqa: E731
        return jax.vmap(lambda g, tau: moved(g, tau).rollout(system, steps, dt))(goals, taus)

    key_goal, key_tau = jax.random.split(jax.random.PRNGKey(0))
    goals = fitted.task.g[None] + 0.05 * jax.random.normal(key_goal, (batch, 3))
    taus = fitted.task.tau * jax.random.uniform(key_tau, (batch,), minval=0.8, maxval=1.2)
    compiled = jax.jit(many).lower(goals, taus).compile()
    jax.block_until_ready(compiled(goals, taus))
    run_s = _best_of(lambda: jax.block_until_ready(compiled(goals, taus)), 5)
    return one, dict(batch=batch, run_s=run_s)


def hdmpjax_rows(demo: np.ndarray, batch: int = 1024) -> list[dict]:
    system = dmp.DMPSystem()
    fitted = dmp.fit_rbf(system, jnp.asarray(demo, jnp.float32), DT, num_basis=BASIS)
    rows = []
    for label, dt, every in (("demo_step", DT, 1), ("1ms", 1e-3, 8)):
        one, many = _hdmpjax_at(fitted, system, demo, dt, every, batch)
        rows += [dict(step=label, **one), dict(step=label, **many)]
    return rows


def bench_peers(batch: int = 1024) -> list[dict]:
    """One row per (library, step[, batch]): rollouts/s and the reproduction error; hdmpjax
    also batched (``batch`` rollouts in one call)."""
    demo = detour()
    rows = []
    for library, fn in (("movement_primitives 0.9.1", movement_primitives_rows),
                        ("pydmps 0.2", pydmps_rows),
                        ("hdmpjax", lambda d: hdmpjax_rows(d, batch))):  # fmt: skip
        try:
            measured = fn(demo)
        except ImportError as err:
            print(f"note: {library} skipped ({err})", flush=True)
            continue
        for m in measured:
            row = {"bench": "dmp_peers", "library": library, "batch": 1, **m}
            row["rollouts_per_s"] = row["batch"] / m["run_s"]
            rows.append(row)
            print(json.dumps(row), flush=True)
    for row in rows:  # against the fastest peer at the same step, one at a time
        peers = [r["rollouts_per_s"] for r in rows if r["library"] != "hdmpjax"
                 and r["step"] == row["step"]]  # fmt: skip
        if peers and row["library"] == "hdmpjax":
            row["speedup_vs_best_peer"] = row["rollouts_per_s"] / max(peers)
    return rows
