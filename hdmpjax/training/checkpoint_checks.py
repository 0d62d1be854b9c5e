"""What a restored checkpoint must pass: its recorded checksum, finite parameters, and the
fields, shapes and dtypes of the state it is restored into (errors that name the array or field
and say why: a damaged step, or one written by another config or version)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import jax
import numpy as np
import orbax.checkpoint as ocp

CHECKSUM = "hdmpjax_sha256.json"
"""Inside each step folder: the sha256 of the saved arrays, written at save, checked at restore."""


def checksum(state: Any) -> str:
    """sha256 over the dtype, shape and bytes of every leaf of ``state`` (in tree order)."""
    digest = hashlib.sha256()
    for leaf in jax.tree_util.tree_leaves(jax.device_get(state)):
        a = np.asarray(leaf)
        digest.update(f"{a.dtype}{a.shape}".encode())
        digest.update(np.ascontiguousarray(a).tobytes())
    return digest.hexdigest()


class CheckpointError(ValueError):
    """A checkpoint that cannot be read (missing, truncated, or of another structure)."""


class ShapeMismatch(CheckpointError):
    """A checkpoint whose arrays have other shapes or dtypes than the state they are restored
    into (orbax would return them as saved): written with another config."""


class StructureMismatch(ShapeMismatch):
    """A checkpoint whose state has other fields than the one it is restored into (written by
    another hdmpjax version, e.g. before ``train.KeptPolicy``, or another config)."""


def _paths(tree: Any, prefix: tuple = ()) -> set[tuple[str, ...]]:
    """The leaf paths of a saved tree's metadata (nested mappings and sequences; empty ones and
    None, an optimiser's empty state, hold no array)."""
    if tree is None:
        return set()
    if hasattr(tree, "keys"):
        items = [(str(k), tree[k]) for k in tree.keys()]
    elif isinstance(tree, (list, tuple)):
        items = [(str(i), v) for i, v in enumerate(tree)]
    else:
        return {prefix}
    return set().union(*(_paths(v, (*prefix, k)) for k, v in items))


def _key(entry: Any) -> str:
    for attr in ("name", "key", "idx"):
        if hasattr(entry, attr):
            return str(getattr(entry, attr))
    return str(entry)


def same_structure(folder: Path, abstract: Any, err: Exception) -> None:
    """``StructureMismatch`` naming the fields that only the checkpoint or only ``abstract``
    has, when restoring ``folder`` failed (``err``) and the saved tree's fields differ; nothing
    when they are the same or the step's metadata cannot be read (a damaged step)."""
    try:
        saved = ocp.StandardCheckpointer().metadata(folder / "default").item_metadata
        have = _paths(saved)
    except Exception:
        return
    want = {
        tuple(_key(k) for k in path) for path, _ in jax.tree_util.tree_leaves_with_path(abstract)
    }
    if not have or have == want:  # unreadable metadata (a damaged step) or the same fields
        return

    def fields(paths):
        heads = sorted({p[0] for p in paths})
        return ", ".join(f"'{h}' ({sum(p[0] == h for p in paths)} arrays)" for h in heads)

    parts = []
    if want - have:
        parts.append(f"this version's state has {fields(want - have)} that the checkpoint lacks")
    if have - want:
        parts.append(f"the checkpoint has {fields(have - want)} that this state lacks")
    raise StructureMismatch(
        f"{folder}: {'; '.join(parts)}: written by another hdmpjax version or config, it cannot "
        "be restored into this one (train again, or use the version that wrote it)"
    ) from err


def same_shapes(folder: Path, abstract: Any, state: Any) -> None:
    want = jax.tree_util.tree_leaves_with_path(abstract)
    got = jax.tree_util.tree_leaves(state)
    for (path, a), b in zip(want, got, strict=True):
        if tuple(a.shape) != tuple(np.shape(b)) or np.dtype(a.dtype) != np.asarray(b).dtype:
            where = jax.tree_util.keystr(path)
            raise ShapeMismatch(
                f"{folder}: {where} is {np.asarray(b).dtype}{list(np.shape(b))} there and "
                f"{np.dtype(a.dtype)}{list(a.shape)} in this config's state: written with "
                "another config"
            )


def verify(folder: Path, state: Any) -> None:
    """``CheckpointError`` when ``state`` does not match the step's recorded checksum, or its
    parameters (``state.agent`` where there is one) are not finite. A step without a checksum
    file (written before checksums, or killed between orbax's rename and the record) is
    checked for finiteness only."""
    record = folder / CHECKSUM
    if record.exists():
        if json.loads(record.read_text())["sha256"] != checksum(state):
            raise CheckpointError("checksum mismatch: its files changed after they were written")
    params = getattr(state, "agent", None)
    for leaf in jax.tree_util.tree_leaves(params):
        a = np.asarray(leaf)
        if np.issubdtype(a.dtype, np.floating) and not np.isfinite(a).all():
            raise CheckpointError("non-finite parameters")
