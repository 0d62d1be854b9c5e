"""Host loop of the via-point experiment: pre-train, train in compiled chunks, log, save, plot."""

from __future__ import annotations

import platform
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import jax
import numpy as np

from hdmpjax.demo.generators import viapoint_line
from hdmpjax.envs.scene_config import resolve_scenes
from hdmpjax.geometry import path_length
from hdmpjax.overrides import to_dict
from hdmpjax.training import checkpoint, devices, rundir
from hdmpjax.training.builder import make_run
from hdmpjax.training.logging import CSVLog, Progress
from hdmpjax.training.signals import Stop
from hdmpjax.training.viapoint import ViaPointConfig

SUCCESS_RADIUS = 0.01  # [m] a via-point counts as passed within 1 cm


def environment() -> dict:
    """Versions and device of this run."""
    import flax
    import optax

    return {
        "python": platform.python_version(),
        "jax": jax.__version__,
        "flax": flax.__version__,
        "optax": optax.__version__,
        "device": jax.devices()[0].device_kind,
        "platform": jax.default_backend(),
    }


class ResumeError(rundir.RunDirError):
    """A run directory cannot be resumed (missing, or written with another config)."""


def prepare_run_dir(
    cfg, out: Path, resume: bool, record: dict | None = None, added: Sequence[str] = ()
) -> None:
    """``rundir.accept``: refuses a directory in use or holding another run (on resume: one
    written with another config than ``cfg``, but for the ``added`` keys its config.json lacks)
    before writing anything in it, takes its lock, and writes ``config.json`` (and ``run.json``
    from ``record``), every scene's ``impl="auto"`` written as the backend it resolves to here
    (``envs.scene_config.resolve_scenes``)."""
    rundir.accept(out, to_dict(resolve_scenes(cfg)), resume, record, added)


def train_chunks(
    cfg, out: Path, name: str, init, chunk, log: CSVLog, resume: bool, shown, beside=None
):
    """The host loop of one agent: pre-training (its state checkpointed in
    ``checkpoints/<name>_pretrained``), compiled chunks, CSV rows, a checkpoint after every
    ``train.checkpoint_every`` chunks and after the last, ranked by its greedy return
    (``checkpoint.Checkpoints``: the last N and the best are kept). The chunk compiles in a
    thread while ``init`` compiles and the device pre-trains; ``beside(states)`` (the states'
    shapes), if given, is host work run once in a thread from the start (e.g. compiling the
    evaluation), joined before this returns.

    With ``resume`` the pre-trained state and the latest complete checkpoint are restored (no
    pre-training; no compile for an agent already done) and the rows logged after it are
    dropped, so a run killed at any point continues bit-identically (the PRNG key is carried).
    SIGTERM / SIGINT finish the chunk in flight, checkpoint it and raise ``Interrupted``.
    """
    owned = Stop._instance is None  # hdmpjax train installs the handlers for the whole process
    stop = Stop.install()
    try:
        return _train_chunks(cfg, out, name, init, chunk, log, resume, shown, beside, stop)
    finally:
        if owned:
            stop.uninstall()


def _train_chunks(cfg, out, name, init, chunk, log, resume, shown, beside, stop):
    started = time.time()  # train.time_limit_s counts pre-training and compile too
    stop.check(name, 0, None)  # a signal during an earlier agent's evaluation
    keys = jax.random.split(jax.random.PRNGKey(cfg.seed), cfg.seeds)
    like = jax.eval_shape(init, keys)
    # before pre-training: room for the pre-trained state and the kept checkpoints
    rundir.check_space(out, checkpoint.nbytes(like[0]))
    helper = Background(beside, like[0]) if beside is not None else None  # from now on
    trained = _pretrain_and_train(
        cfg, out, name, init, chunk, log, resume, shown, stop, started, keys, like
    )
    if helper is not None:
        helper.result()  # done before the evaluation that follows needs it
    return trained


def _pretrain_and_train(cfg, out, name, init, chunk, log, resume, shown, stop, started, keys, like):
    root = out / "checkpoints"
    directory, pretrained = root / name, root / f"{name}_pretrained"
    if resume:
        for folder in (directory, pretrained):
            for path in checkpoint.clean_temporary(folder):
                print(f"[{name}] removed {path}, left by a killed save", flush=True)
    precompiling = None
    if resume and checkpoint.latest_step(pretrained) is not None:
        states, pre_losses, pre_positions = checkpoint.restore(pretrained, like)
        print(f"[{name}] pre-trained state restored from {pretrained}", flush=True)
    else:  # the chunk compiles in a thread while init compiles here and the device pre-trains
        precompiling = Background(compiled, chunk, like[0])
        states, pre_losses, pre_positions = jax.block_until_ready(init(keys))
        checkpoint.save(pretrained, 0, (states, pre_losses, pre_positions), keep=1)
        print(f"[{name}] pre-trained and initialised in {time.time() - started:.0f} s", flush=True)
    if cfg.train.budget_note():
        print(f"[{name}] note: {cfg.train.budget_note()}", flush=True)
    done = 0
    if resume:
        if checkpoint.latest_step(directory) is not None:
            done, states = checkpoint.restored_step(directory, states)
        log.drop_after(name, done)  # rows of a chunk logged but not checkpointed are redone
    stop.check(name, done, directory)
    if done >= cfg.train.total_iterations:
        print(f"[{name}] already trained ({done} iterations): not compiled again", flush=True)
        return states, pre_losses, pre_positions
    progress = Progress(cfg.train.total_iterations, name)
    if precompiling is None:
        chunk, compile_s = compiled(chunk, states)
        print(f"[{name}] training chunk compiled in {compile_s:.0f} s", flush=True)
    else:
        chunk, compile_s = precompiling.result()
        print(f"[{name}] training chunk compiled in {compile_s:.0f} s, beside pre-training",
              flush=True)  # fmt: skip
    if (spread := devices.chunk_devices(chunk)) > 1:
        print(f"[{name}] each iteration's episodes spread over {spread} devices", flush=True)
    last_chunk_s, unsaved = 0.0, None
    per_chunk, every = cfg.train.chunk_iterations, cfg.train.checkpoint_every
    with checkpoint.Checkpoints(directory, keep=cfg.train.keep_checkpoints) as saved:
        while done < cfg.train.total_iterations:
            if over_budget(cfg.train.time_limit_s, time.time() - started, last_chunk_s):
                print(
                    f"[{name}] stopped at iteration {done}: the next chunk (~{last_chunk_s:.0f}"
                    f" s) would end past train.time_limit_s={cfg.train.time_limit_s:g}",
                    flush=True,
                )
                break
            chunk_start = time.time()
            states, metrics = chunk(states)
            metrics = jax.device_get(metrics)
            last_chunk_s = time.time() - chunk_start
            log.write(name, done, metrics)
            done += per_chunk
            # ranked by the greedy return (mean over seeds) measured in the chunk's last
            # iteration, i.e. of the policy one update before the one saved
            unsaved = (done, float(np.mean(metrics["eval_return"][:, -1])))
            progress.update(done, {k: float(np.mean(metrics[k][:, -1])) for k in shown})
            if stop.signum is not None or (done // per_chunk) % every == 0:
                saved.save(unsaved[0], states, unsaved[1])
                unsaved = None
            stop.check(name, done, directory)
        if unsaved is not None:  # the run ended (its iterations or its budget) between saves
            saved.save(unsaved[0], states, unsaved[1])
    # the evaluation that follows runs on one device, as its programs were compiled for
    return devices.on_one_device(states), pre_losses, pre_positions


class Background:
    """``fn(*args)`` in a daemon thread from construction; ``result()`` joins it and returns
    its value or raises its exception here. XLA's compile releases the GIL, so compiles in
    threads overlap one another and the device's work (an XLA:CPU compile in a thread stalled
    a Python loop in the main thread by at most 5 ms). A daemon thread, not a
    ``concurrent.futures`` worker: a run stopped by a signal exits without waiting for a compile
    it no longer needs (an executor's threads are joined at exit)."""

    def __init__(self, fn, *args):
        self._value, self._error = None, None
        self._thread = threading.Thread(target=self._run, args=(fn, args), daemon=True)
        self._thread.start()

    def _run(self, fn, args) -> None:
        try:
            self._value = fn(*args)
        except BaseException as error:  # noqa: BLE001 (raised again by result())
            self._error = error

    def result(self):
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._value


def trained_iterations(states, actor_delay: int, name: str = "hrl") -> dict:
    """The iterations a run's carry ``states`` (batched over seeds) has trained, and how many of
    them updated the actors (those past ``train.actor_delay``). When none did, it says so: the
    evaluated policy is then the pre-trained one, not an RL result (an ``improve`` run stopped by
    its budget at its actor delay was one)."""
    done = int(np.asarray(jax.device_get(states.iteration)).reshape(-1)[0])
    moved = max(0, done - actor_delay)
    if moved == 0:
        print(
            f"[{name}] the actors never moved ({done} iterations, train.actor_delay="
            f"{actor_delay}): the evaluated policy is the pre-trained one",
            flush=True,
        )
    return {"iterations": done, "actor_iterations": moved}


def compiled(fn, *args):
    """``fn`` compiled ahead of time for ``args`` when it is a ``jax.jit`` function (else as it
    is), and the seconds that took: the chunk times that ``over_budget`` extrapolates are then
    runs alone, not a compile (once a first 10-iteration chunk of 113 s, ~70 s of it
    compile, stopped ``improve`` at iteration 10, before its actors had moved)."""
    t0 = time.time()
    if hasattr(fn, "lower"):
        fn = fn.lower(*args).compile()
    return fn, time.time() - t0


def over_budget(limit_s: float, elapsed_s: float, next_chunk_s: float) -> bool:
    """Whether a chunk lasting ``next_chunk_s`` (the last one's time, compile excluded) would
    end past ``limit_s`` (0: no limit)."""
    return bool(limit_s) and elapsed_s + next_chunk_s > limit_s


def run_viapoint(cfg: ViaPointConfig, out: Path, resume: bool = False, demo=None) -> dict:
    """Trains HRL and flat DDPG on ``cfg.seeds`` seeds each from the demo (``demo``, a
    (T + 1, D) array, or the generated line); writes the run directory ``out``."""
    prepare_run_dir(cfg, out, resume)
    demo = viapoint_line(cfg.demo_seed).position if demo is None else np.asarray(demo)
    log = CSVLog(out / "metrics.csv")
    summary: dict = {"environment": environment(), "via_points": cfg.task.via_points}
    trajectories = {"demo": demo}
    start = time.time()
    for name, hierarchical in (("hrl", True), ("flat", False)):
        t0 = time.time()
        _, init, chunk, evaluate = make_run(cfg, demo, hierarchical)
        shown = ("via1_dist", "via2_dist", "goal_dist", "eval_return")
        states, pre_losses, pre_positions = train_chunks(
            cfg, out, name, init, chunk, log, resume, shown
        )
        final = jax.device_get(evaluate(states))
        positions = np.asarray(final.positions)
        trajectories[name] = positions
        trajectories[f"{name}_pretrained"] = np.asarray(pre_positions)
        d1 = np.linalg.norm(positions[:, cfg.task.via_steps[0]] - cfg.task.via_points[0], axis=-1)
        d2 = np.linalg.norm(positions[:, cfg.task.via_steps[1]] - cfg.task.via_points[1], axis=-1)
        dg = np.linalg.norm(positions[:, -1] - demo[-1], axis=-1)
        summary[name] = {
            "via1_dist_m": d1.tolist(),
            "via2_dist_m": d2.tolist(),
            "goal_dist_m": dg.tolist(),
            "seeds_through_both_within_1cm": int(
                np.sum((d1 <= SUCCESS_RADIUS) & (d2 <= SUCCESS_RADIUS))
            ),
            "return": np.asarray(final.extrinsic).sum(-1).tolist(),
            "path_length_m": [path_length(p) for p in positions],
            "pretrain_loss": {k: np.asarray(v).tolist() for k, v in pre_losses.items()},
            "wall_s": time.time() - t0,
        }
    summary["demo_path_length_m"] = path_length(demo)
    summary["wall_s"] = time.time() - start
    rundir.savez(out / "trajectories.npz", **trajectories)
    rundir.write_json(out / "summary.json", summary)
    return summary
