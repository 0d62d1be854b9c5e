"""Orbax checkpoints of the whole training carry (the only module that imports orbax)."""

from __future__ import annotations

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


def restore(directory: str | Path, like: Any, step: int | None = None) -> Any:
    """Reads step ``step`` (default: the latest) into the structure of ``like``."""
    directory = Path(directory).absolute()
    if not directory.exists():
        raise FileNotFoundError(f"no checkpoint directory at {directory}")
    with ocp.CheckpointManager(directory) as manager:
        step = manager.latest_step() if step is None else step
        if step is None:
            raise FileNotFoundError(f"no checkpoint in {directory}")
        abstract = jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, like)
        return manager.restore(step, args=ocp.args.StandardRestore(abstract))
