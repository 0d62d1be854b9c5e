"""Physics and control throughput of the UR3 pick-place env (MJX-JAX, or MJX-Warp for a
``--variant`` with ``impl=warp``) vs batch size + C baseline.

Timing follows the mjx ``testspeed`` / diffrax habit: compile measured apart from run time
(``jax.jit(f).lower(...).compile()``), then the min over ``--repeats`` runs with
``block_until_ready``.

* ``physics``: ``lax.scan`` of ``vmap(mjx.step)``, controls held at the home keyframe (object
  resting on the floor, 4 contacts active).
* ``env``: ``lax.scan`` of ``vmap(env.step)`` over the first control steps of the case-1 demo
  (IK + 4 sub-steps).
* ``c_rollout``: ``mujoco.rollout`` of the same held-control physics, ``--threads`` MjData.
* ``profile`` (``--profile``): where an ``mjx.step`` spends its time, from the cumulative
  stages of ``mujoco/mjx/_src/forward.py`` timed as separate programs (``bench_profile.py``).

Each ``--variant`` is a set of ``SceneConfig`` number keys
(``max_contact_points=16,timestep=0.004``)
plus ``precision=default|high|highest`` (the matmul precision the programs are traced under); the
throughput levers. Usage: ``python experiments/bench_physics.py --out runs/bench_cpu.json
--batches 1 4 16 64 --variant max_contact_points=16 max_contact_points=16,max_geom_pairs=8``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from importlib import metadata

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from bench_profile import batched, profile_stages
from benchmark import timed  # experiments/benchmark.py: compile apart, best of repeats
from mujoco import mjx
from mujoco import rollout as mj_rollout
from physics_variants import buffer_sizes, make_variant

from hdmpjax.demo import ur3_demos
from hdmpjax.envs import UR3PickPlace


def bench_physics(env: UR3PickPlace, d0: mjx.Data, batch: int, nstep: int, repeats: int) -> dict:
    """Held-control mjx.step throughput for one batch size, every env starting at ``d0``.

    ``d0`` is broadcast rather than reset per env (a vmapped reset is one more ~25 s GPU compile
    per batch size; MJX-Warp's data is batched by its reset, which keeps per-model buffers
    unbatched); the C baseline also starts every env from the same state."""
    m = env.mjx_model
    if env.config.impl == "warp":  # MJX-Warp leaves some data unbatched: batch its own reset
        data = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch)).data
    else:
        data = batched(d0, batch)

    def run(d):
        def body(d, _):
            with jax.numpy_rank_promotion("allow"):
                return jax.vmap(mjx.step, (None, 0))(m, d), None

        d = jax.lax.scan(body, d, length=nstep)[0]
        return d.qpos, contacts(d)

    t_c, t_r = timed(run, data, repeats=repeats)
    return {"batch": batch, "nstep": nstep, "compile_s": t_c, "run_s": t_r,
            "physics_steps_per_s": batch * nstep / t_r,
            "realtime_factor": batch * nstep * env.mj_model.opt.timestep / t_r,
            **contact_use(env, run(data)[1])}  # fmt: skip


def contacts(d: mjx.Data) -> jax.Array:
    """MJX-Warp's contact count over the whole batch at the last step (-1 for MJX-JAX, whose
    contact slots are per episode)."""
    return jnp.max(getattr(d._impl, "nacon", jnp.full((1,), -1, jnp.int32)))


def contact_use(env: UR3PickPlace, nacon: jax.Array) -> dict:
    """The batch's contacts against MJX-Warp's shared buffer: a row whose contacts reach the
    buffer dropped some, and its physics is not the scene's."""
    if env.config.impl != "warp":
        return {}
    nacon, slots = int(jax.device_get(nacon)), env.config.warp_nconmax * env.config.warp_worlds
    return {"contacts": nacon, "naconmax": slots, "contact_overflow": nacon >= slots}


def bench_env(env: UR3PickPlace, batch: int, nctrl: int, repeats: int) -> dict:
    """env.step (IK + sub-steps) throughput on the first nctrl control steps of the case-1 demo."""
    demo = ur3_demos.pick_and_place()
    acts = np.concatenate([demo.position, demo.orientation, demo.gripper[:, None]], axis=1)[:nctrl]
    acts = jnp.broadcast_to(jnp.asarray(acts, jnp.float32)[:, None], (nctrl, batch, 8))
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch))

    def run(s, a):
        s = jax.lax.scan(lambda s, a: (jax.vmap(env.step)(s, a), None), s, a)[0]
        return s.metrics["tcp_err"], s.metrics["nonfinite"], contacts(s.data)

    t_c, t_r = timed(run, state, acts, repeats=repeats)
    err, bad, nacon = jax.device_get(run(state, acts))
    return {"batch": batch, "nctrl": nctrl, "compile_s": t_c, "run_s": t_r,
            "control_steps_per_s": batch * nctrl / t_r,
            "physics_steps_per_s": batch * nctrl * env.n_substeps / t_r,
            "final_tcp_err_max_m": float(np.max(err)), "nonfinite": float(np.max(bad)),
            **contact_use(env, nacon)}  # fmt: skip


def check_playback(env: UR3PickPlace) -> dict:
    """Full case-1 demo and the same with the gripper never closing, run on this device."""
    demo = ur3_demos.pick_and_place()
    acts = np.concatenate([demo.position, demo.orientation, demo.gripper[:, None]], axis=1)
    acts_open = acts.copy()
    acts_open[:, 7] = 0.0
    acts = jnp.asarray(np.stack([acts, acts_open], axis=1), jnp.float32)  # (T, 2, 8)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), 2))

    def body(s, a):
        s = jax.vmap(env.step)(s, a)
        return s, s.metrics

    def run(s, a):
        return jax.lax.scan(body, s, a)[1]

    t_c, t_r = timed(run, state, acts, repeats=1)
    m = jax.device_get(run(state, acts))
    err = m["tcp_err"][:, 0]
    return {"compile_s": t_c, "run_s": t_r, "tcp_err_mean_m": float(err.mean()),
            "tcp_err_max_m": float(err.max()), "placed": float(m["on_shelf"][-1, 0]),
            "object_final": m["object_pos"][-1, 0].tolist(),
            "open_gripper_object_final": m["object_pos"][-1, 1].tolist(),
            "open_gripper_placed": float(m["on_shelf"][-1, 1]),
            "nonfinite": float(m["nonfinite"].max())}  # fmt: skip


def bench_c(env: UR3PickPlace, batch: int, nstep: int, threads: int, repeats: int) -> dict:
    """mujoco.rollout of the held-control physics with ``threads`` MjData (C MuJoCo baseline)."""
    m = env.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    init = np.tile(state0, (batch, 1))
    ctrl = np.tile(d.ctrl, (batch, nstep, 1))
    datas = [mujoco.MjData(m) for _ in range(threads)]
    mj_rollout.rollout(m, datas, init, ctrl)  # warm-up
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        mj_rollout.rollout(m, datas, init, ctrl)
        best = min(best, time.perf_counter() - t0)
    return {"batch": batch, "nstep": nstep, "threads": threads, "run_s": best,
            "physics_steps_per_s": batch * nstep / best}  # fmt: skip


def bench_variant(text: str, args: argparse.Namespace, result: dict) -> None:
    """The check, physics and env rows of one ``--variant`` at each batch, appended to
    ``result`` and written after each batch. MJX-Warp gets an env per batch, its shared
    contact buffer sized for that batch."""
    env, keys, precision = make_variant(text, 2)
    t0 = time.perf_counter()  # MJX-Warp builds its CUDA kernels here, at first use (~150 s cold)
    d0 = jax.block_until_ready(jax.jit(env.reset)(jax.random.PRNGKey(0)).data)
    result["first_reset"].append({"variant": text, "s": time.perf_counter() - t0})
    print("first_reset", result["first_reset"][-1], flush=True)
    with jax.default_matmul_precision(precision):
        if args.check:
            sizes = {"variant": text, **keys, "precision": precision, **buffer_sizes(env, d0)}
            result["check"].append({**sizes, **check_playback(env)})
            print("check", result["check"][-1], flush=True)
        for b in args.batches:
            if env.config.impl == "warp":
                env = make_variant(text, b)[0]
            sizes = {"variant": text, **keys, "precision": precision, **buffer_sizes(env, d0)}
            rate = bench_physics(env, d0, b, args.nstep, args.repeats)
            result["physics"].append({**sizes, **rate})
            print("physics", result["physics"][-1], flush=True)
            if not args.skip_env:
                result["env"].append({**sizes, **bench_env(env, b, args.nctrl, args.repeats)})
                print("env", result["env"][-1], flush=True)
            _write(args.out, result)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True)
    p.add_argument("--batches", type=int, nargs="+", default=[1, 4, 16, 64])
    p.add_argument("--nstep", type=int, default=100, help="physics steps per timed run")
    p.add_argument("--nctrl", type=int, default=25, help="control steps per timed env run")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, default=os.cpu_count())
    p.add_argument("--c-batch", type=int, default=256)
    p.add_argument("--skip-env", action="store_true")
    p.add_argument("--check", action="store_true", help="full case-1 playback on this device first")
    p.add_argument("--max-contact-points", type=int, nargs="+", default=[-1],
                   help="MJX contact caps to time (-1: none); C MuJoCo has none")  # fmt: skip
    p.add_argument(
        "--variant",
        nargs="+",
        default=[],
        help="SceneConfig int keys, precision and disable, comma-separated (replaces the caps)",
    )
    p.add_argument("--profile", type=int, nargs="*", default=[],
                   help="batches to time the step's stages at (first variant)")  # fmt: skip
    args = p.parse_args()

    env = UR3PickPlace()
    dev = jax.devices()[0]
    result = {
        "device_kind": dev.device_kind, "platform": dev.platform, "host": platform.node(),
        "cpu_count": os.cpu_count(), "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "versions": {"jax": jax.__version__, "jaxlib": metadata.version("jaxlib"),
                     "mujoco": mujoco.__version__, "mujoco_mjx": metadata.version("mujoco-mjx"),
                     "python": platform.python_version()},
        "model": {"nv": env.mj_model.nv, "timestep": env.mj_model.opt.timestep,
                  "iterations": env.mj_model.opt.iterations,
                  "ls_iterations": env.mj_model.opt.ls_iterations,
                  "n_substeps": env.n_substeps},
        "args": vars(args), "physics": [], "env": [], "c_rollout": [], "check": [], "profile": [],
        "first_reset": [], "errors": [],
    }  # fmt: skip
    for threads in sorted({1, args.threads}):  # the baseline first: it must not be timed out
        result["c_rollout"].append(bench_c(env, args.c_batch, args.nstep, threads, args.repeats))
        print("c_rollout", result["c_rollout"][-1], flush=True)
    variants = args.variant or [f"max_contact_points={c}" for c in args.max_contact_points]
    for text in variants:
        try:  # one variant that cannot run here (MJX-Warp without a CUDA GPU) ends only itself
            bench_variant(text, args, result)
        except (RuntimeError, ValueError, NotImplementedError) as err:
            result["errors"].append({"variant": text, "error": f"{type(err).__name__}: {err}"})
            print("error", result["errors"][-1], flush=True)
            _write(args.out, result)
    if not args.profile:
        return
    env, _, precision = make_variant(variants[0])  # the profile last: its rows are the slowest
    if env.config.impl != "jax":
        raise SystemExit("--profile times MJX-JAX's stages: its first --variant must use impl=jax")
    d0 = jax.jit(env.reset)(jax.random.PRNGKey(0)).data
    with jax.default_matmul_precision(precision):
        for b in args.profile:
            row = profile_stages(env, d0, b, 20, args.repeats)
            result["profile"].append({"variant": variants[0], **row})
            print("profile", result["profile"][-1], flush=True)
            _write(args.out, result)


def _write(path: str, result: dict) -> None:
    with open(path, "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
