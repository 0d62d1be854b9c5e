"""A replay buffer that lives on the device, as pure functions over a ring of fixed capacity.

``init`` allocates zeros shaped like one example transition, ``add`` writes a batch at the ring
position (overwriting the oldest entries once full) and ``sample`` draws uniformly among the
filled slots only. Everything is jittable and vmappable (one buffer per seed).
"""

from __future__ import annotations

from typing import Any

import chex
import jax
import jax.numpy as jnp
from flax import struct
from jax import Array


@struct.dataclass
class BufferState:
    """Ring storage: ``data`` leaves have a leading axis of ``capacity``."""

    data: Any
    position: Array  # () int32, next slot to write
    size: Array  # () int32, number of filled slots

    @property
    def capacity(self) -> int:
        return jax.tree_util.tree_leaves(self.data)[0].shape[0]


def init(example: Any, capacity: int) -> BufferState:
    """An empty buffer for transitions shaped like ``example`` (a pytree of one transition)."""
    data = jax.tree_util.tree_map(lambda x: jnp.zeros((capacity, *jnp.shape(x)), x.dtype), example)
    return BufferState(data=data, position=jnp.zeros((), jnp.int32), size=jnp.zeros((), jnp.int32))


def add(buffer: BufferState, batch: Any, valid: Array | None = None) -> BufferState:
    """Writes a batch (leaves with a leading axis ``n <= capacity``) at the ring position.

    ``valid`` (n,) bool, optional: only those rows are written, packed in order (a row that is
    not valid, e.g. from a non-finite episode, never reaches the buffer).

    Raises:
      ValueError: n > capacity.
      AssertionError (``chex``): a leaf of ``batch`` is not (n, *that leaf's example shape), or
        ``valid`` is not (n,) (``.at[].set`` would otherwise broadcast or drop rows silently).
    """
    n = jax.tree_util.tree_leaves(batch)[0].shape[0]
    capacity = buffer.capacity
    if n > capacity:
        raise ValueError(f"batch of {n} transitions does not fit a buffer of {capacity}")
    jax.tree_util.tree_map(lambda d, b: chex.assert_shape(b, (n, *d.shape[1:])), buffer.data, batch)
    if valid is not None:
        chex.assert_shape(valid, (n,))
    if valid is None:
        index, count = (buffer.position + jnp.arange(n)) % capacity, n
    else:
        offset = jnp.cumsum(valid.astype(jnp.int32)) - 1
        index = jnp.where(valid, (buffer.position + offset) % capacity, capacity)  # dropped
        count = jnp.sum(valid.astype(jnp.int32))
    data = jax.tree_util.tree_map(lambda d, b: d.at[index].set(b, mode="drop"), buffer.data, batch)
    return BufferState(
        data=data,
        position=(buffer.position + count) % capacity,
        size=jnp.minimum(buffer.size + count, capacity),
    )


def sample(buffer: BufferState, key: Array, batch_size: int) -> Any:
    """``batch_size`` transitions drawn uniformly (with replacement) from the filled slots."""
    index = jax.random.randint(key, (batch_size,), 0, jnp.maximum(buffer.size, 1))
    return jax.tree_util.tree_map(lambda d: d[index], buffer.data)
