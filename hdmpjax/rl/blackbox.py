"""Black-box policy improvement in normalised coordinates ``z`` (``theta = theta0 + scale z``).

Both optimisers share one pure interface, ``init(key) -> state``, ``ask(key, state) -> (z (N, P),
state)``, ``tell(z, returns, state) -> state``, ``mean(state) -> z``, ``sigma(state) -> ()``,
maximise the returns, and start from ``z = 0`` (the demo's fit) with ``sigma0`` (1: the
per-parameter exploration ``scale``).

PI^BB (Stulp & Sigaud 2012, "Path integral policy improvement with covariance matrix
adaptation", ICML, and "Policy improvement methods: between black-box optimization and episodic
reinforcement learning"; as in dmpbbo's ``UpdaterMean`` with exponential weighting and
``UpdaterCovarDecay``)::

    eps_i ~ N(0, Sigma),   R_i = return of theta + eps_i,        i = 1..N
    w_i  = exp(h (R_i - max_j R_j) / (max_j R_j - min_j R_j + 1e-12)) / sum_j (...)
    theta <- theta + sum_i w_i eps_i,   Sigma <- decay^2 Sigma

with eliteness ``h`` (10) and ``Sigma = sigma^2 diag(scale^2)`` (``sigma <- decay sigma``).

CMA-ES (Hansen 2016, arXiv:1604.00772) is ``evosax.algorithms.CMA_ES`` (evosax 0.3.2, which
minimises: it is told ``-R``), initialised at ``z = 0`` with ``std_init = sigma0``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct
from jax import Array


class Optimizer(NamedTuple):
    init: Any
    ask: Any
    tell: Any
    mean: Any
    sigma: Any


@struct.dataclass
class PIBBState:
    mean: Array  # (P,) z
    sigma: Array  # () exploration std in z


def sanitize(returns: Array) -> Array:
    """Non-finite returns (a physics blow-up) count as the worst finite one of the batch."""
    finite = jnp.isfinite(returns)
    worst = jnp.min(jnp.where(finite, returns, jnp.inf))
    worst = jnp.where(jnp.isfinite(worst), worst, 0.0)
    return jnp.where(finite, returns, worst)


def pibb_weights(returns: Array, eliteness: float) -> Array:
    """``w_i`` of PI^BB (module docstring), normalised to sum to 1."""
    returns = sanitize(returns)
    hi, lo = jnp.max(returns), jnp.min(returns)
    w = jnp.exp(eliteness * (returns - hi) / (hi - lo + 1e-12))
    return w / jnp.sum(w)


def pibb(population: int, dims: int, eliteness: float = 10.0, decay: float = 0.95,
         sigma0: float = 1.0) -> Optimizer:  # fmt: skip
    """PI^BB with a decaying isotropic (in z) covariance."""

    def init(key: Array) -> PIBBState:
        del key
        return PIBBState(mean=jnp.zeros(dims), sigma=jnp.asarray(sigma0, jnp.float32))

    def ask(key: Array, state: PIBBState):
        eps = state.sigma * jax.random.normal(key, (population, dims))
        return state.mean[None] + eps, state

    def tell(z: Array, returns: Array, state: PIBBState) -> PIBBState:
        w = pibb_weights(returns, eliteness)
        mean = state.mean + w @ (z - state.mean[None])
        return PIBBState(mean=mean, sigma=state.sigma * decay)

    return Optimizer(init, ask, tell, lambda s: s.mean, lambda s: s.sigma)


def cmaes(population: int, dims: int, sigma0: float = 1.0) -> Optimizer:
    """evosax's CMA-ES on ``-R`` (its default weights, negative weights and step-size control)."""
    from evosax.algorithms import CMA_ES

    es = CMA_ES(population_size=population, solution=jnp.zeros(dims))
    params = es.default_params.replace(std_init=jnp.asarray(sigma0, jnp.float32))

    def init(key: Array):
        return es.init(key, jnp.zeros(dims), params)

    # evosax broadcasts (P,) against (N, P): allowed here even where rank promotion raises
    def ask(key: Array, state):
        with jax.numpy_rank_promotion("allow"):
            return es.ask(key, state, params)

    def tell(z: Array, returns: Array, state):
        # tell's key only feeds evosax's metrics; the update itself is deterministic
        with jax.numpy_rank_promotion("allow"):
            state, _ = es.tell(jax.random.PRNGKey(0), z, -sanitize(returns), state, params)
        return state

    return Optimizer(init, ask, tell, lambda s: s.mean, lambda s: s.std)


def make_optimizer(method: str, population: int, dims: int, eliteness: float, decay: float,
                   sigma0: float = 1.0):  # fmt: skip
    """``"pibb"`` or ``"cmaes"`` for a population of ``population`` in ``dims`` dimensions."""
    if method == "pibb":
        return pibb(population, dims, eliteness, decay, sigma0)
    if method == "cmaes":
        return cmaes(population, dims, sigma0)
    raise ValueError(f"unknown black-box method {method!r}; choose 'pibb' or 'cmaes'")
