"""Orbax checkpoints of the whole training carry (the only module that imports orbax)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import jax
import orbax.checkpoint as ocp


def save(directory: str | Path, step: int, state: Any, keep: int = 3) -> Path:
    """Writes ``state`` (any pytree of arrays) as step ``step``; keeps the last ``keep`` steps.

    Orbax writes into a temporary folder and renames it when complete, so a process killed
    mid-write leaves the previous step intact.
    """
    directory = Path(directory).absolute()
    options = ocp.CheckpointManagerOptions(max_to_keep=keep, create=True)
    with ocp.CheckpointManager(directory, options=options) as manager:
        manager.save(step, args=ocp.args.StandardSave(jax.device_get(state)))
        manager.wait_until_finished()
    return directory / str(step)


def latest_step(directory: str | Path) -> int | None:
    """The newest complete step in ``directory`` (None if there is none)."""
    directory = Path(directory).absolute()
    if not directory.exists():
        return None
    with ocp.CheckpointManager(directory) as manager:
        return manager.latest_step()


class CheckpointError(ValueError):
    """A checkpoint that cannot be read (missing, truncated, or of another structure)."""


def _newest_readable(directory: Path, like: Any, steps: list[int]) -> tuple[int, Any, list[int]]:
    """(step, state, unreadable newer steps) of the first of ``steps`` that restores."""
    abstract = jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, like)
    errors, unreadable = [], []
    with ocp.CheckpointManager(directory) as manager:
        for step in steps:
            try:
                state = manager.restore(step, args=ocp.args.StandardRestore(abstract))
            except Exception as err:  # orbax / tensorstore raise many types for a bad file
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
    """(step, state) of the newest readable checkpoint, for resuming: newer unreadable steps are
    renamed ``<step>.unreadable`` (kept for inspection, out of the way of the next save)."""
    directory, steps = _steps(directory)
    step, state, unreadable = _newest_readable(directory, like, steps)
    for bad in unreadable:
        (directory / str(bad)).rename(directory / f"{bad}.unreadable")
    return step, state
