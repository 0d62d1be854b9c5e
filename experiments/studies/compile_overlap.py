"""Whether a run's compiles overlap when they run in threads: ``pickplace``'s ``init`` (the
pre-training and a probe batch of MJX episodes), its training chunk and its evaluation program,
compiled one after another and then all three at once, on this host.

``python experiments/studies/compile_overlap.py --set seeds=1 --set train.num_envs=1``
(a tiny batch: compile time hardly depends on it). Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import threading
import time

import jax

from hdmpjax import registry
from hdmpjax.training.pickplace import make_pickplace
from hdmpjax.training.pickplace_config import demonstration
from hdmpjax.training.pickplace_eval import evaluation_program


def programs(overrides):
    """The three programs' compile calls for ``pickplace`` under ``overrides``, fresh."""
    _, cfg = registry.load("pickplace", overrides)
    _, init, chunk, evaluate, _ = make_pickplace(cfg, demonstration(cfg))
    keys = jax.random.split(jax.random.PRNGKey(cfg.seed), cfg.seeds)
    like = jax.eval_shape(init, keys)
    return {
        "init": lambda: init.lower(keys).compile(),
        "chunk": lambda: chunk.lower(like[0]).compile(),
        "evaluation": lambda: evaluation_program(cfg, evaluate, like[0]),
    }


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--set", action="append", default=[], dest="overrides")
    args = p.parse_args()
    serial = {name: timed(fn) for name, fn in programs(args.overrides).items()}
    jax.clear_caches()
    together, threads = {}, []
    for name, fn in programs(args.overrides).items():
        threads.append(threading.Thread(target=lambda n=name, f=fn: together.update({n: timed(f)})))
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    row = {"serial_s": serial, "serial_total_s": sum(serial.values()), "threads_s": together}
    print(json.dumps({**row, "threads_wall_s": wall, "cpu_count": os.cpu_count()}))


if __name__ == "__main__":
    main()
