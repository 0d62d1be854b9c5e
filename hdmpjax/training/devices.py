"""The episodes of an iteration spread over the local devices (``train.devices``).

The rollouts are ~98 % of a pick-and-place iteration on MJX-Warp (docs/BENCHMARKS.md, "where
the time goes"), the networks, replay writes and updates 1.6 %. So only the episode lanes are
split: ``shard_map`` over a 1-D mesh (axis ``episodes``) gives each device its
``num_envs / devices`` exploring lanes plus the greedy lane, and everything else of the chunk
(buffers, updates, the kept policy) is one replicated program, as on one device. A run on N
devices is then the one-device run, lane for lane: the same keys, episodes, buffer and updates
(to float tolerance), so its checkpoints are replicated arrays that resume on any number of
devices. The cost is the updates done on every device: with the 1.6 % split, Amdahl's law caps
the strong-scaling efficiency near 0.95 at 4 devices and 0.9 at 8 (an estimate, not measured).
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from hdmpjax.overrides import ConfigError

AXIS = "episodes"


def episode_mesh(devices: int, num_envs: int) -> Mesh | None:
    """The mesh of ``train.devices`` local devices for ``num_envs`` exploring episodes per
    iteration, or None for one device (the chunk then has no ``shard_map``). ``devices=0``
    takes the most local devices among which ``num_envs`` divides (all of them, for a batch of
    a power of two on 2, 4 or 8 GPUs). ConfigError when more devices are asked for than there
    are, or when ``num_envs`` does not divide among those asked for."""
    local = jax.local_devices()
    count = devices
    if devices == 0:
        count = max(n for n in range(1, len(local) + 1) if num_envs % n == 0)
    if count > len(local):
        kinds = sorted({d.device_kind for d in local})
        raise ConfigError(
            f"train.devices={devices}, but this process sees {len(local)} device(s) "
            f"({', '.join(kinds)}; platform {jax.default_backend()})"
        )
    if count == 1:
        return None
    if num_envs % count:
        raise ConfigError(
            f"train.num_envs={num_envs} does not divide among {count} devices "
            f"(train.devices={devices}): use a multiple of {count}, or fewer devices"
        )
    return Mesh(np.asarray(local[:count]), (AXIS,))


def jit_on_mesh(mesh: Mesh | None) -> dict:
    """``jax.jit``'s keyword arguments that put a chunk's carry, in and out, whole on every
    device of ``mesh`` (none without a mesh: the default placement)."""
    if mesh is None:
        return {}
    whole = NamedSharding(mesh, PartitionSpec())
    return {"in_shardings": whole, "out_shardings": whole}


def lanes(episodes: Callable, mesh: Mesh | None) -> Callable:
    """``run(shared, batch, extra) -> (batch_out, extra_out)`` from ``episodes(shared, *args)``,
    which maps each leading-axis lane of ``args`` to a lane of its output: ``batch`` (a tuple of
    arrays with ``num_envs`` lanes) and ``extra`` (the same arrays, one lane: the greedy
    episode) run as one batch of ``num_envs + 1`` lanes. With a mesh, each device runs its
    ``num_envs / devices`` lanes of ``batch`` and the extra lane (the same on every device:
    device 0's is returned), ``shared`` replicated."""

    def together(shared, batch, extra):
        joined = tuple(jnp.concatenate([b, e[None]]) for b, e in zip(batch, extra, strict=True))
        out = episodes(shared, *joined)
        head = jax.tree_util.tree_map(lambda x: x[:-1], out)
        return head, jax.tree_util.tree_map(lambda x: x[-1:], out)

    if mesh is None:
        return lambda shared, batch, extra: _first(together(shared, batch, extra))
    split, whole = PartitionSpec(AXIS), PartitionSpec()
    # check_vma off: the episode scan's carry starts from replicated values (the state) and
    # turns per-device once the lanes' keys enter; every output is declared per-device anyway
    per_device = jax.shard_map(
        together, mesh=mesh, in_specs=(whole, split, whole), out_specs=(split, split),
        check_vma=False,
    )  # fmt: skip
    return lambda shared, batch, extra: _first(per_device(shared, batch, extra))


def chunk_devices(compiled) -> int:
    """The devices an ahead-of-time compiled chunk runs on (1 for a plain function)."""
    shardings = jax.tree_util.tree_leaves(getattr(compiled, "input_shardings", None))
    return len(shardings[0].device_set) if shardings else 1


def on_one_device(tree):
    """``tree`` on the first local device: a replicated carry becomes the one-device carry that
    the evaluations, compiled ahead of time beside training, were compiled for (no transfer
    between devices: each holds the whole array)."""
    return jax.device_put(tree, jax.local_devices()[0])


def _first(pair):
    head, extra = pair
    return head, jax.tree_util.tree_map(lambda x: x[0], extra)
