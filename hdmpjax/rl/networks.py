"""Actor and critic networks (paper sec. IV): 3 hidden ReLU layers of 32 (actor) and 128 (critic).

Both networks standardise their inputs with fixed constants, and the actor maps its last layer
affinely to ``out_mean + out_std * y``. The constants live in a separate flax collection
(``"constants"``) taken from the pre-training data, so optimisers see only ``"params"``. The affine
map is not a bound: unlike the author's released code (tanh onto mean +- 1 std of the demo's
forcing targets) the policy can leave the demonstration's range.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

if TYPE_CHECKING:
    from hdmpjax.rl.ddpg_config import DDPGConfig


class MLP(nn.Module):
    """ReLU hidden layers and a linear output layer. ``dtype`` is the dtype the layers compute
    in (None: float32); the parameters stay float32 (flax's ``param_dtype``), and the output is
    float32 either way, so ``bfloat16`` changes only the matmuls and activations."""

    hidden: Sequence[int]
    out_dim: int
    dtype: Any = None

    @nn.compact
    def __call__(self, x: Array) -> Array:
        for width in self.hidden:
            x = nn.relu(nn.Dense(width, dtype=self.dtype)(x))
        return nn.Dense(self.out_dim, dtype=self.dtype)(x).astype(jnp.float32)


def _constant(module: nn.Module, name: str, init: float, size: int, ndim: int) -> Array:
    """A fixed vector from the ``"constants"`` collection, shaped to broadcast over ``ndim``."""
    value = module.variable("constants", name, lambda: jnp.full((size,), init)).value
    return value.reshape((1,) * (ndim - 1) + (size,))


class Actor(nn.Module):
    """Deterministic policy ``a = out_mean + out_std * MLP((obs - in_mean) / in_std)``."""

    action_dim: int
    hidden: Sequence[int] = (32, 32, 32)
    dtype: Any = None

    @nn.compact
    def __call__(self, obs: Array) -> Array:
        in_mean = _constant(self, "in_mean", 0.0, obs.shape[-1], obs.ndim)
        in_std = _constant(self, "in_std", 1.0, obs.shape[-1], obs.ndim)
        out_mean = _constant(self, "out_mean", 0.0, self.action_dim, obs.ndim)
        out_std = _constant(self, "out_std", 1.0, self.action_dim, obs.ndim)
        y = MLP(self.hidden, self.action_dim, self.dtype)((obs - in_mean) / in_std)
        return out_mean + out_std * y


class Critic(nn.Module):
    """Action value ``Q(obs, action)`` of standardised inputs; returns shape ``obs.shape[:-1]``."""

    hidden: Sequence[int] = (128, 128, 128)
    dtype: Any = None

    @nn.compact
    def __call__(self, obs: Array, action: Array) -> Array:
        return MLP(self.hidden, 1, self.dtype)(_standardised(self, obs, action))[..., 0]


def _standardised(module: nn.Module, obs: Array, action: Array) -> Array:
    """``(concat(obs, action) - in_mean) / in_std`` with the critic's constants."""
    x = jnp.concatenate([obs, action], axis=-1)
    in_mean = _constant(module, "in_mean", 0.0, x.shape[-1], x.ndim)
    in_std = _constant(module, "in_std", 1.0, x.shape[-1], x.ndim)
    return (x - in_mean) / in_std


class QuadraticCritic(nn.Module):
    """Action value quadratic in the action, the normalized advantage function of Gu et al.
    (2016), ``V - 1/2 (u - mu)^T P (u - mu)`` with ``P = L L^T``, written with ``b = P mu`` (and
    the constant in V): ``Q(o, a) = V(o) + b(o)^T u - 1/2 |L(o)^T u|^2`` with ``u`` the standardised
    action (its first ``dims`` dimensions; all when -1), ``V, b, L`` heads of one MLP on the
    standardised observation and ``L`` lower-triangular with a softplus diagonal, so the value has
    one maximum ``u* = (L L^T)^-1 b`` per observation. Where the critic's data are a few
    exploring actions around the current policy's (the meta-controller's goals), this is a local
    model that is right away from the samples wherever the return is close to quadratic, as a
    black-box method's update assumes; an MLP in ``(o, a)`` is free to bend between and past them.
    Same inputs and constants as ``Critic``."""

    action_dim: int
    dims: int = -1
    hidden: Sequence[int] = (128, 128, 128)
    dtype: Any = None

    @nn.compact
    def __call__(self, obs: Array, action: Array) -> Array:
        z = _standardised(self, obs, action)
        n = self.action_dim if self.dims < 0 else self.dims
        z_obs, u = z[..., : obs.shape[-1]], z[..., obs.shape[-1] : obs.shape[-1] + n]
        heads = MLP(self.hidden, 1 + n + n * (n + 1) // 2, self.dtype)(z_obs)
        value, b, entries = heads[..., 0], heads[..., 1 : 1 + n], heads[..., 1 + n :]
        rows, cols = np.tril_indices(n)
        lower = jnp.zeros(heads.shape[:-1] + (n, n)).at[..., rows, cols].set(entries)
        diag = jnp.arange(n)
        lower = lower.at[..., diag, diag].set(nn.softplus(lower[..., diag, diag]) + 1e-3)
        v = jnp.einsum("...ij,...i->...j", lower, u)  # L^T u
        return value + jnp.sum(b * u, axis=-1) - 0.5 * jnp.sum(v**2, axis=-1)


def _stats(x: Array, floor: float) -> tuple[Array, Array]:
    x = x.reshape(-1, x.shape[-1])
    return jnp.mean(x, axis=0), jnp.maximum(jnp.std(x, axis=0), floor)


def init_actor(key: Array, actor: Actor, obs: Array, actions: Array, floor: float = 1e-2) -> dict:
    """Initial actor variables with constants taken from example ``obs`` and ``actions``."""
    variables = actor.init(key, obs[:1])
    in_mean, in_std = _stats(obs, floor)
    out_mean, out_std = _stats(actions, floor)
    constants = dict(in_mean=in_mean, in_std=in_std, out_mean=out_mean, out_std=out_std)
    return {"params": variables["params"], "constants": constants}


def init_critic(
    key: Array, critic: Critic, obs: Array, actions: Array, floor: float = 1e-2
) -> dict:
    """Initial critic variables standardising ``concat(obs, action)`` by example data."""
    variables = critic.init(key, obs[:1], actions[:1])
    in_mean, in_std = _stats(jnp.concatenate([obs, actions], axis=-1), floor)
    return {"params": variables["params"], "constants": dict(in_mean=in_mean, in_std=in_std)}


def count_params(variables: dict) -> int:
    """Number of trainable parameters."""
    return sum(x.size for x in jax.tree_util.tree_leaves(variables["params"]))


CRITIC_HEADS = ("mlp", "quadratic")
NETWORK_DTYPES = ("float32", "bfloat16")


def network_dtype(cfg: DDPGConfig):
    """The compute dtype ``cfg.network_dtype`` names (None for float32, flax's default)."""
    if cfg.network_dtype not in NETWORK_DTYPES:
        raise ValueError(
            f"unknown network_dtype {cfg.network_dtype!r}; choose from {NETWORK_DTYPES}"
        )
    return None if cfg.network_dtype == "float32" else jnp.bfloat16


def make_critic(cfg: DDPGConfig, action_dim: int, dims: int = -1) -> Critic | QuadraticCritic:
    """The critic network that ``cfg.critic_head`` names; a quadratic one over the first ``dims``
    action dimensions (those a learner picks; -1: all)."""
    dtype = network_dtype(cfg)
    if cfg.critic_head == "mlp":
        return Critic(dtype=dtype)
    if cfg.critic_head == "quadratic":
        return QuadraticCritic(action_dim=action_dim, dims=dims, dtype=dtype)
    raise ValueError(f"unknown critic_head {cfg.critic_head!r}; choose from {CRITIC_HEADS}")
