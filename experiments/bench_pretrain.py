"""Pre-training's device time: the sub- and meta-actor of every seed fitted to the demo.

What is timed is what ``make_run``'s ``init`` does before its first episode: for each of
``seeds`` seeds (``vmap``), the sub-actor regressed onto the options' forcing targets and the
meta-actor onto the options' goals (``fit_actors``, the experiment's pre-training settings),
``--iters`` full-batch Adam steps each. Variants: ``two_loops`` (the two fits one ``lax.scan``
after the other), ``one_loop`` (both in one scan: each step takes a step of both, as pre-training
does) and ``one_loop_unrollN`` (that scan's loop body holding N steps). Compile time is
reported apart (the first call minus the best later one), with the time per step and the final
losses (equal across variants to float rounding).

``python experiments/bench_pretrain.py --out runs/bench_pretrain.json --iters 30000``;
``--experiment`` (``pickplace``, the default, or ``pickplace_case2``) and ``--set KEY=VALUE``
pick the config.
"""

from __future__ import annotations

import argparse
import json

import jax
import numpy as np
from bench_train import time_chunk  # experiments/bench_train.py: compile apart, best of repeats

from hdmpjax import registry
from hdmpjax.rl.regression import fit_actors
from hdmpjax.training.builder import build, pretrain_problems
from hdmpjax.training.hrl_config import pretrain_settings
from hdmpjax.training.pickplace import demonstration


def pretraining(cfg, variant: str):
    """``keys (seeds, 2) -> (sub_losses, meta_losses)`` of one variant, jitted."""
    agent, targets = build(cfg, demonstration(cfg), hierarchical=True)[:2]
    rates = pretrain_settings(cfg)
    unroll = int(variant.removeprefix("one_loop_unroll")) if "unroll" in variant else 1

    def one_seed(key):
        key_sub, key_meta, _ = jax.random.split(key, 3)  # as make_run's init splits it
        sub, meta = pretrain_problems(agent, targets, key_sub, key_meta)
        if variant == "two_loops":
            ((_, sub_losses),) = fit_actors([sub], cfg.pretrain_iters, **rates)
            ((_, meta_losses),) = fit_actors([meta], cfg.pretrain_iters, **rates)
        else:
            fitted = fit_actors([sub, meta], cfg.pretrain_iters, **rates, unroll=unroll)
            (_, sub_losses), (_, meta_losses) = fitted
        return sub_losses[-1], meta_losses[-1]

    return jax.jit(jax.vmap(one_seed))


def bench(cfg, variant: str, repeats: int) -> dict:
    fn = pretraining(cfg, variant)
    keys = jax.random.split(jax.random.PRNGKey(cfg.seed), cfg.seeds)
    # time_chunk threads a state through its calls: here the keys, the same every call
    first, best, (sub, meta) = time_chunk(lambda k: (k, fn(k)), keys, repeats)
    return {
        "variant": variant,
        "seeds": cfg.seeds,
        "iters": cfg.pretrain_iters,
        "compile_s": round(first - best, 2),
        "run_s": round(best, 3),
        "us_per_step": round(1e6 * best / cfg.pretrain_iters, 1),
        "sub_loss": np.asarray(sub).tolist(),
        "meta_loss": np.asarray(meta).tolist(),
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True)
    p.add_argument("--experiment", default="pickplace", choices=("pickplace", "pickplace_case2"))
    p.add_argument("--iters", type=int, default=30_000)
    p.add_argument("--variants", nargs="+", default=["two_loops", "one_loop", "one_loop_unroll8"])
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args(argv)
    for v in args.variants:
        ok = v in ("two_loops", "one_loop") or v.removeprefix("one_loop_unroll").isdigit()
        if not ok:
            raise SystemExit(f"unknown variant {v!r}: two_loops, one_loop or one_loop_unrollN")
    _, cfg = registry.load(args.experiment, [*args.set, f"pretrain_iters={args.iters}"])
    rows = []
    for variant in args.variants:
        rows.append(bench(cfg, variant, args.repeats))
        print(json.dumps(rows[-1]), flush=True)
    device = str(jax.devices()[0].device_kind)
    meta = {"device": device, "jax": jax.__version__, "experiment": args.experiment}
    with open(args.out, "w") as f:
        json.dump({**meta, "results": rows}, f, indent=1)


if __name__ == "__main__":
    main()
