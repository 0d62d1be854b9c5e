"""Pick-and-place training throughput against batch: one compiled iteration of ``pickplace``.

What is timed is ``make_pickplace``'s chunk at ``iterations_per_chunk=1``: ``num_envs``
episodes of 1350 control steps (DMP options + IK + 4 MJX sub-steps each, one ``lax.scan``),
their replay writes, ``sub_updates`` + ``meta_updates`` DDPG steps and the greedy evaluation
episode, for one seed, the actors moving (``actor_delay=0``). Compile time is reported apart
(the first call minus the best later one). Each ``--variant`` splits the iteration: ``full``
(the experiment's step), ``no_updates`` (``sub_updates = meta_updates = 1``: rollouts and replay
writes), ``no_physics`` (``physics=False``: DMPs, networks and updates without MJX), so that
physics, networks and updates are read from differences; two are precision levers of the full
iteration: ``bf16_networks`` (``sub`` / ``meta.network_dtype=bfloat16``) and
``default_precision`` (traced under ``jax.default_matmul_precision("default")`` instead of the
process's setting, ``highest`` in ``gpu_run.sh``); ``short_solver`` is a physics lever:
the constraint solver's iterations 5 -> 3 and its line search's 8 -> 4 (``env.solver_iterations``
/ ``env.ls_iterations``: MJX's line search is a ``scan`` of that many steps, each computed for
every episode of a ``vmap``, its solver a ``while_loop`` of up to that many trips, run until
every episode of the batch has converged), which kept the open-loop placement to 0.3 mm and the
friction grasp on CPU (docs/BENCHMARKS.md, "Throughput levers, checked on CPU"); ``two_substeps``
is another: a 4 ms physics step (``env.timestep``), 2 sub-steps per 8 ms control step instead of
4 (docs/BENCHMARKS.md, "Two physics sub-steps per control step"). Variants join with ``+``:
``no_physics+bf16_networks`` times a lever on the part of the iteration it acts on (the
networks and updates, ~2 % of a physics iteration on MJX-Warp). Device
memory is the peak the allocator reports (GPU only). Pre-training is cut to 200 steps: it does
not change the cost of an iteration (every array has a fixed shape).

``python experiments/bench_pickplace_train.py --out runs/bench_pp.json --batches 1280 4096``;
``--set KEY=VALUE`` changes the experiment's config first (``--set env.impl=warp``: MJX-Warp).
``--devices 1 2 4`` times each row on that many local devices (``train.devices``: the episodes
spread over them, the rest replicated), the batches per iteration in all (strong scaling), or
per device with ``--per-device`` (weak scaling); a row's ``devices`` says which.
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import jax
import numpy as np
from bench_train import time_chunk  # experiments/bench_train.py: compile apart, best of repeats

from hdmpjax.envs import UR3PickPlace
from hdmpjax.envs.scene_config import resolve_scenes
from hdmpjax.overrides import apply_overrides
from hdmpjax.training.pickplace import (
    PickPlaceConfig,
    demonstration,
    env_config,
    make_pickplace,
)

VARIANTS = (
    "full", "no_updates", "no_physics", "bf16_networks", "default_precision", "short_solver",
    "two_substeps",
)  # fmt: skip


def parts(variant: str) -> set[str]:
    """The variants that ``variant`` joins with ``+``, each checked by name."""
    names = set(variant.split("+"))
    for name in sorted(names):
        if name not in VARIANTS:
            raise SystemExit(f"unknown variant {name!r}; choose from {VARIANTS}, joined by '+'")
    return names


def config(num_envs: int, variant: str, base: PickPlaceConfig | None = None) -> PickPlaceConfig:
    """The ``pickplace`` defaults at ``num_envs`` episodes per iteration, one seed, buffers
    sized for one iteration at least, under ``variant`` (``+`` joins several)."""
    names = parts(variant)
    base = PickPlaceConfig() if base is None else base
    per_iteration = num_envs * base.task.num_steps
    train = dataclasses.replace(
        base.train,
        num_envs=num_envs,
        iterations_per_chunk=1,
        actor_delay=0,
        sub_buffer=max(base.train.sub_buffer, per_iteration),
        meta_buffer=max(base.train.meta_buffer, num_envs * 5),
    )
    if "no_updates" in names:
        train = dataclasses.replace(train, sub_updates=1, meta_updates=1)
    if "short_solver" in names:
        env = dataclasses.replace(base.env, solver_iterations=3, ls_iterations=4)
        base = dataclasses.replace(base, env=env)
    if "two_substeps" in names:
        base = dataclasses.replace(base, env=dataclasses.replace(base.env, timestep=0.004))
    if "bf16_networks" in names:
        base = dataclasses.replace(
            base,
            sub=dataclasses.replace(base.sub, network_dtype="bfloat16"),
            meta=dataclasses.replace(base.meta, network_dtype="bfloat16"),
        )
    return dataclasses.replace(
        base, seeds=1, pretrain_iters=200, train=train, physics="no_physics" not in names
    )


def peak_memory_bytes() -> int | None:
    """The device allocator's peak bytes in use (None where the backend does not say)."""
    stats = jax.devices()[0].memory_stats() or {}
    return stats.get("peak_bytes_in_use")


def bench_iteration(
    num_envs: int,
    variant: str,
    repeats: int = 2,
    base: PickPlaceConfig | None = None,
    devices: int = 1,
) -> dict:
    """One row: compile, seconds per iteration and the rates for ``num_envs`` under ``variant``
    (of ``base``, the defaults if None), its episodes spread over ``devices``."""
    cfg = config(num_envs, variant, base)
    cfg = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, devices=devices))
    precision = jax.config.jax_default_matmul_precision  # the process's (None: XLA's default)
    if "default_precision" in parts(variant):
        precision = "default"
    with jax.default_matmul_precision(precision):  # traced (and compiled) under it
        _, init, chunk, _, _ = make_pickplace(cfg, demonstration(cfg))
        states, _, _ = jax.block_until_ready(init(jax.random.split(jax.random.PRNGKey(0), 1)))
        first, best, metrics = time_chunk(chunk, states, repeats)
    steps = cfg.task.num_steps
    substeps = UR3PickPlace(env_config(cfg)).n_substeps if cfg.physics else 0
    updates = cfg.train.sub_updates + cfg.train.meta_updates
    finite = bool(np.all(np.isfinite(np.asarray(jax.device_get(metrics["eval_return"])))))
    row = {
        "what": f"pickplace training iteration, {variant}",
        "variant": variant,
        "impl": cfg.env.impl,
        "num_envs": num_envs,
        "devices": devices,
        "episode_steps": steps,
        "compile_s": first - best,
        "iteration_s": best,
        "episodes_per_s": num_envs / best,
        "control_steps_per_s": num_envs * steps / best,
        "physics_steps_per_s": num_envs * steps * substeps / best if cfg.physics else None,
        "updates_per_s": updates / best,
        "peak_memory_bytes": peak_memory_bytes(),
        "eval_return_finite": finite,
        "matmul_precision": precision,
    }
    print(json.dumps(row), flush=True)
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True)
    p.add_argument("--batches", type=int, nargs="+", default=[1280, 4096])
    p.add_argument("--variants", nargs="+", default=["full"], help=f"of {VARIANTS}, '+' joins")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--devices", type=int, nargs="+", default=[1], help="local device counts")
    p.add_argument("--per-device", action="store_true", help="--batches per device")
    args = p.parse_args()
    if max(args.devices) > jax.local_device_count():
        raise SystemExit(f"--devices {max(args.devices)}: {jax.local_device_count()} here")
    for variant in args.variants:
        parts(variant)  # every name checked before the first row compiles
    base = resolve_scenes(apply_overrides(PickPlaceConfig(), args.set))
    dev = jax.devices()[0]
    result = {"device_kind": dev.device_kind, "jax": jax.__version__, "set": args.set, "rows": []}
    for n in args.devices:
        for b in args.batches:
            total = b * n if args.per_device else b
            for variant in args.variants:
                result["rows"].append(bench_iteration(total, variant, args.repeats, base, n))
                with open(args.out, "w") as f:
                    json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
