"""Orbax checkpoints of the whole training carry: save, rank, restore, fall back past a damaged
step (the checks a restored step must pass: `checkpoint_checks`). With `checkpoint_checks`, the
only modules that import orbax."""

from __future__ import annotations

import errno
import json
import os
import shutil
import sys
from pathlib import Path
from typing import Any

import jax
import numpy as np
import orbax.checkpoint as ocp
from orbax.checkpoint.checkpoint_managers import preservation_policy as policies

from hdmpjax.training import rundir
from hdmpjax.training.checkpoint_checks import (
    CHECKSUM,
    CheckpointError,
    ShapeMismatch,
    StructureMismatch,  # noqa: F401 (raised through restore: part of this module's API)
    checksum,
    same_shapes,
    same_structure,
    verify,
)


def nbytes(state: Any) -> int:
    """Bytes of the arrays of ``state`` (arrays or ``jax.ShapeDtypeStruct``s): about one
    checkpoint's size on disk."""
    leaves = jax.tree_util.tree_leaves(state)
    return int(sum(np.prod(x.shape, dtype=np.int64) * np.dtype(x.dtype).itemsize for x in leaves))


def _os_error(err: BaseException | None) -> OSError | None:
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, OSError):
            return err
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return None


def _rank(metrics: dict) -> float:
    """The greedy return a step is ranked by; NaN ranks last, so it never becomes the best."""
    value = float(metrics["eval_return"])
    return value if np.isfinite(value) else -np.inf


def _manager(directory: Path, keep: int | None, ranked: bool = True) -> ocp.CheckpointManager:
    """The orbax manager of one agent's checkpoints: steps ranked by ``_rank`` of their
    metrics; with ``keep``, it keeps the newest ``keep`` steps and the best one
    (``AnyPreservationPolicy([LatestN(keep), BestN(n=1)])``) and deletes the rest. Not
    ``ranked`` (steps saved without a return, e.g. the pre-trained state): the newest ``keep``."""
    policy = None
    if keep is not None and ranked:
        best = policies.BestN(get_metric_fn=_rank, n=1, keep_checkpoints_without_metrics=False)
        policy = policies.AnyPreservationPolicy([policies.LatestN(n=keep), best])
    elif keep is not None:
        policy = policies.LatestN(n=keep)
    options = ocp.CheckpointManagerOptions(  # synchronous: the host loop waits for each save
        best_fn=_rank if ranked else None,
        best_mode="max",
        preservation_policy=policy,
        create=keep is not None,
        enable_async_checkpointing=False,
    )
    return ocp.CheckpointManager(directory, options=options)


class Checkpoints:
    """One agent's checkpoints, one long-lived orbax ``CheckpointManager`` (use as a context
    manager): ``save`` writes a step with its greedy return; the newest ``keep`` steps and the
    best one by that return are kept, older ones deleted by orbax's preservation policy.

    Orbax writes into a temporary folder and renames it when complete, so a process killed
    mid-write leaves the previous step intact. Each step folder then gets ``CHECKSUM`` (the
    arrays' sha256), which ``restore`` verifies. A failed write (a full disk: orbax raises from
    its event loop) is raised as an ``OSError`` naming the step folder and the cause; the next
    ``save`` tries again (a run resumed after it rewrites the lost step and its metrics).
    """

    def __init__(self, directory: str | Path, keep: int = 3, ranked: bool = True):
        self.directory = Path(directory).absolute()
        self._manager = _manager(self.directory, keep, ranked)

    def __enter__(self) -> Checkpoints:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        try:
            self._manager.close()
        except Exception:  # a failed save already raised; closing must not mask it
            pass

    def save(self, step: int, state: Any, eval_return: float | None = None) -> Path:
        state = jax.device_get(state)
        metrics = None if eval_return is None else {"eval_return": float(eval_return)}
        folder = self.directory / str(step)
        try:
            self._manager.save(step, args=ocp.args.StandardSave(state), metrics=metrics)
            self._manager.wait_until_finished()
            rundir.write_text(folder / CHECKSUM, json.dumps({"sha256": checksum(state)}))
        except Exception as err:
            self._manager.reload()  # forget the step that was not written
            raise _write_error(err, folder, state) from err
        return folder

    def best_step(self) -> int | None:
        return self._manager.best_step()


def _write_error(err: Exception, folder: Path, state: Any) -> Exception:
    """``err`` as an ``OSError`` naming ``folder`` and its cause (with the bytes a checkpoint
    needs), when it comes from the file system or the disk is full; else ``err`` itself."""
    cause = _os_error(err)
    if cause is None and shutil.disk_usage(folder.parent.parent).free < nbytes(state):
        cause = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    if cause is None:
        return err
    message = f"{cause.strerror or cause} (a checkpoint needs about {nbytes(state)} bytes)"
    return OSError(cause.errno, message, str(folder))


def save(directory: str | Path, step: int, state: Any, keep: int = 3) -> Path:
    """Writes ``state`` (any pytree of arrays) as step ``step`` and keeps the last ``keep``
    steps: ``Checkpoints.save`` for a single write, without a return to rank it by."""
    with Checkpoints(directory, keep, ranked=False) as saved:
        return saved.save(step, state)


def clean_temporary(directory: str | Path) -> list[Path]:
    """Removes the ``*.orbax-checkpoint-tmp*`` folders that killed saves leave in ``directory``
    (no live process writes there: the run directory's lock is held); returns them."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    stale = sorted(directory.glob("*.orbax-checkpoint-tmp*"))
    for path in stale:
        shutil.rmtree(path, ignore_errors=True) if path.is_dir() else path.unlink()
    return stale


def latest_step(directory: str | Path) -> int | None:
    """The newest complete step in ``directory`` (None if there is none)."""
    directory = Path(directory).absolute()
    if not directory.exists():
        return None
    with ocp.CheckpointManager(directory) as manager:
        return manager.latest_step()


def best(directory: str | Path) -> tuple[int, float] | None:
    """(step, greedy return) of the step in ``directory`` with the best greedy return (None if
    no step has one)."""
    directory = Path(directory).absolute()
    if not directory.exists():
        return None
    with _manager(directory, None) as manager:
        step = manager.best_step() if manager.all_steps() else None
        return None if step is None else (step, float(manager.metrics(step)["eval_return"]))


def best_step(directory: str | Path) -> int | None:
    """The step of ``best(directory)``, None if there is none."""
    found = best(directory)
    return None if found is None else found[0]


def _newest_readable(directory: Path, like: Any, steps: list[int]) -> tuple[int, Any, list[int]]:
    """(step, state, unreadable newer steps) of the first of ``steps`` that restores."""
    abstract = jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, like)
    errors, unreadable = [], []
    with ocp.CheckpointManager(directory) as manager:
        for step in steps:
            try:
                state = manager.restore(step, args=ocp.args.StandardRestore(abstract))
                same_shapes(directory / str(step), abstract, state)
                verify(directory / str(step), state)
            except ShapeMismatch:
                raise  # another config's run: not a damaged step to fall back from
            except Exception as err:  # orbax / tensorstore raise many types for a bad file
                same_structure(directory / str(step), abstract, err)
                first = (str(err).strip().splitlines() or [type(err).__name__])[0][:200]
                errors.append(f"step {step}: {type(err).__name__}: {first}")
                unreadable.append(step)
                print(f"warning: checkpoint {directory / str(step)} unreadable ({first})",
                      file=sys.stderr)  # fmt: skip
                continue
            return step, state, unreadable
    raise CheckpointError(f"no readable checkpoint in {directory}: " + "; ".join(errors))


def _steps(directory: str | Path) -> tuple[Path, list[int]]:
    directory = Path(directory).absolute()
    if not directory.exists():
        raise FileNotFoundError(f"no checkpoint directory at {directory}")
    with ocp.CheckpointManager(directory) as manager:
        steps = sorted(manager.all_steps(), reverse=True)
    if not steps:
        raise FileNotFoundError(f"no checkpoint in {directory}")
    return directory, steps


def restore(directory: str | Path, like: Any, step: int | None = None) -> Any:
    """Reads step ``step`` (default: the newest readable one) into the structure of ``like``.

    Without ``step``, a newest step that cannot be read (a truncated file, a disk that filled
    up) is reported on stderr and the next older one is tried, so one bad write loses one
    chunk, not the run. ``CheckpointError`` names the directory and each step's error when none
    can be read.
    """
    directory, steps = _steps(directory)
    return _newest_readable(directory, like, steps if step is None else [step])[1]


def restored_step(directory: str | Path, like: Any) -> tuple[int, Any]:
    """(step, state) of the newest readable checkpoint, for resuming: newer unreadable steps
    (truncated, failing their checksum, non-finite parameters) are renamed
    ``<step>.unreadable`` (kept for inspection, out of the way of the next save); the temporary
    folders of killed saves are removed first."""
    clean_temporary(directory)
    directory, steps = _steps(directory)
    step, state, unreadable = _newest_readable(directory, like, steps)
    for bad in unreadable:
        (directory / str(bad)).rename(directory / f"{bad}.unreadable")
    return step, state


def restore_trained(directory: str | Path, init, keys, which: str = "latest") -> Any:
    """A run's trained states from ``directory``: the ``latest`` or the ``best`` checkpoint
    (by greedy return), in the structure of ``init(keys)[0]`` (``jax.eval_shape``: nothing is
    pre-trained or run)."""
    if which not in ("latest", "best"):
        raise ValueError(f"checkpoint must be 'latest' or 'best', not {which!r}")
    like = jax.eval_shape(init, keys)[0]
    return restore(directory, like, best_step(directory) if which == "best" else None)
