"""The whole training step on the UR3 in MJX, fused vs a Python loop.

Task: ``improve`` (paper V-A: 400 control steps of 8 ms, 4 physics sub-steps each, DMP options,
both controllers). *Fused*: one compiled call runs a training iteration: ``num_envs`` episodes
(DMP + MJX in one ``lax.scan``), replay writes, ``sub_updates`` + ``meta_updates`` DDPG steps
and the greedy evaluation episode. *Loop*: the same agent stepping the same environment from
Python, as a user might write it: one jitted (vmapped) control step per call, one jitted
replay write and one jitted DDPG update per call, with the same greedy lane in the batch.
Compile time is reported apart. Both share one config, pre-training and initial state per
batch; ``overrides`` (``--set KEY=VALUE`` of ``benchmark.py``) change ``improve``'s config
first, e.g. ``env.impl=warp`` (both step MJX-Warp, its contact buffer sized for the batch).
``python experiments/benchmark.py --train-batches 4 16`` runs it (with the DMP rows).
"""

from __future__ import annotations

import dataclasses
import json
import time

import jax
import numpy as np

from hdmpjax.demo import ur3_demos
from hdmpjax.envs import UR3PickPlace, for_batch
from hdmpjax.envs.scene_config import resolve_scenes
from hdmpjax.overrides import apply_overrides
from hdmpjax.rl import replay
from hdmpjax.tasks.ur3_plant import make_plant
from hdmpjax.training.builder import make_run, trainer_reward
from hdmpjax.training.hrl_config import episodes_at_once
from hdmpjax.training.reach import ReachConfig


def config(num_envs: int, overrides: tuple[str, ...] = ()) -> ReachConfig:
    """``improve``'s config for one seed at ``num_envs`` episodes per iteration, one iteration
    per chunk, its sub-controller buffer grown to hold at least one iteration's transitions
    (the default 200,000 holds 500 episodes of 400 steps: the batch 1024 row once stopped on
    it), after ``overrides`` (``KEY=VALUE``, as ``--set`` takes them)."""
    base = resolve_scenes(apply_overrides(ReachConfig(), list(overrides)))
    per_iteration = num_envs * base.task.num_steps
    train = dataclasses.replace(
        base.train,
        num_envs=num_envs,
        iterations_per_chunk=1,
        sub_buffer=max(base.train.sub_buffer, per_iteration),
    )
    return dataclasses.replace(base, seeds=1, pretrain_iters=200, train=train)


def _setup(num_envs: int, overrides: tuple[str, ...] = ()):
    """``(cfg, demo, agent, init, chunk)`` of one seed; the plant is ``run_reach``'s
    (``cfg.env``, MJX-Warp's buffer sized for the iteration's episodes)."""
    cfg = config(num_envs, overrides)
    demo_full = ur3_demos.detour_reach(cfg.demo_seed)
    demo = np.asarray(demo_full.position)
    env = UR3PickPlace(for_batch(cfg.env, episodes_at_once(cfg)))
    plant = make_plant(demo_full.orientation[0], env=env)
    agent, init, chunk, _ = make_run(cfg, demo, True, plant)
    return cfg, demo, agent, init, chunk


def time_chunk(chunk, states, repeats: int):
    """(first call's seconds, best of ``repeats`` later calls, the last metrics) of a compiled
    training chunk, each call continuing from the previous one's states."""
    t0 = time.perf_counter()
    states, metrics = jax.block_until_ready(chunk(states))
    first = time.perf_counter() - t0
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        states, metrics = jax.block_until_ready(chunk(states))
        best = min(best, time.perf_counter() - t0)
    return first, best, metrics


def bench_fused(setup, states, repeats: int) -> dict:
    """The fused row; ``chunk`` donates ``states``, so this row runs after the loop's."""
    cfg, _, _, _, chunk = setup
    first, best, _ = time_chunk(chunk, states, repeats)
    return _row("fused", cfg, cfg.train.num_envs, first - best, best)


def loop_step(cfg: ReachConfig, demo: np.ndarray, agent, num_envs: int):
    """The loop's jitted pieces of an episode: ``(start, step, scales, x0)``; ``step`` is one
    control step of ``num_envs`` exploring lanes and one greedy lane (``scales`` (B + 1, K + 1),
    the trainer's per-option noise scales), vmapped over the lanes."""
    reward_fn = trainer_reward(cfg, jax.numpy.asarray(demo[-1], jax.numpy.float32))
    x0 = jax.numpy.asarray(demo[0], jax.numpy.float32)
    start = jax.jit(jax.vmap(agent.start, in_axes=(None, 0)))
    step = jax.jit(
        jax.vmap(
            lambda st, c, row, e: agent.step(st, reward_fn, e, c, row), in_axes=(None, 0, None, 0)
        )
    )
    width = len(agent.config.segment_ends) + 1
    scales = jax.numpy.concatenate([jax.numpy.ones((num_envs, width)), jax.numpy.zeros((1, width))])
    return start, step, scales, x0


def bench_loop(setup, states, repeats: int) -> dict:
    cfg, demo, agent, _, _ = setup
    num_envs = cfg.train.num_envs
    ts = jax.tree_util.tree_map(lambda x: x[0], states)
    start, step, scales, x0 = loop_step(cfg, demo, agent, num_envs)
    finish = jax.jit(jax.vmap(agent.finish, in_axes=(None, 0, 1)))
    add = jax.jit(replay.add)
    flat = jax.jit(lambda tree: jax.tree_util.tree_map(lambda x: x.reshape(-1, *x.shape[2:]), tree))

    def make_update(learner):
        def update(ls, buf, key):
            batch = replay.sample(buf, key, learner.config.batch_size)
            return learner.update(ls, batch, key, True)[0]

        return jax.jit(update)

    sub_update, meta_update = make_update(agent.sub), make_update(agent.meta)
    rows = [np.asarray(a) for a in agent.schedule()]

    def iteration(ts, key):
        agent_state = ts.agent
        carry = start(x0, jax.random.split(key, num_envs + 1))
        outs = []
        for i in range(cfg.task.num_steps):
            carry, out = step(agent_state, carry, tuple(r[i] for r in rows), scales)
            outs.append(out)
        outs = jax.tree_util.tree_map(lambda *xs: jax.numpy.stack(xs), *outs)
        both = finish(x0, carry, outs)
        episodes = jax.tree_util.tree_map(lambda x: x[:num_envs], both)  # the greedy lane: metrics
        sub_buf = add(ts.sub_buffer, flat(episodes.sub))
        meta_buf = add(ts.meta_buffer, flat(episodes.meta))
        sub, meta = agent_state.sub, agent_state.meta
        for k in jax.random.split(key, cfg.train.sub_updates):
            sub = sub_update(sub, sub_buf, k)
        for k in jax.random.split(key, cfg.train.meta_updates):
            meta = meta_update(meta, meta_buf, k)
        agent_state = agent_state.replace(sub=sub, meta=meta)
        return ts.replace(agent=agent_state, sub_buffer=sub_buf, meta_buffer=meta_buf)

    t0 = time.perf_counter()
    ts = jax.block_until_ready(iteration(ts, jax.random.PRNGKey(1)))
    first = time.perf_counter() - t0
    best = float("inf")
    for r in range(repeats):
        t0 = time.perf_counter()
        ts = jax.block_until_ready(iteration(ts, jax.random.PRNGKey(2 + r)))
        best = min(best, time.perf_counter() - t0)
    return _row("python_loop", cfg, num_envs, first - best, best)


def _row(kind: str, cfg, num_envs: int, compile_s: float, run_s: float) -> dict:
    updates = cfg.train.sub_updates + cfg.train.meta_updates
    row = {
        "what": f"training iteration, {kind}",
        "num_envs": num_envs,
        "episode_steps": cfg.task.num_steps,
        "compile_s": compile_s,
        "iteration_s": run_s,
        "episodes_per_s": num_envs / run_s,
        "control_steps_per_s": num_envs * cfg.task.num_steps / run_s,
        "updates_per_s": updates / run_s,
        "impl": cfg.env.impl,
    }
    print(json.dumps(row), flush=True)
    return row


def bench_training(
    batches: list[int], repeats: int = 2, overrides: tuple[str, ...] = (), on_row=None
) -> list[dict]:
    """Loop and fused rows per batch size, both from one pre-training and initial state, with
    the loop/fused time ratio on the fused rows; ``on_row(rows)`` after each row (the caller
    writes what it has: a part's time limit then keeps the rows it reached)."""
    rows = []
    for b in batches:
        setup = _setup(b, overrides)
        init = setup[3]
        states, _, _ = init(jax.random.split(jax.random.PRNGKey(0), 1))
        loop = bench_loop(setup, states, repeats)
        rows.append(loop)
        if on_row:
            on_row(rows)
        fused = bench_fused(setup, states, repeats)
        fused["speedup_vs_python_loop"] = loop["iteration_s"] / fused["iteration_s"]
        rows.append(fused)
        if on_row:
            on_row(rows)
    return rows
