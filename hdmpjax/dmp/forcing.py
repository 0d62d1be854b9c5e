"""Forcing-term approximators ``f(s)`` of a DMP.

Classical baseline (Ijspeert et al. 2013): normalised Gaussian basis functions in phase space,

    f(s) = s * sum_i psi_i(s) w_i / sum_i psi_i(s),   psi_i(s) = exp(-h_i (s - c_i)^2),

with centres ``c_i = exp(-alpha * i / (N - 1))`` spaced evenly in time and widths set from the
spacing of neighbouring centres. The network alternative (paper sec. III-A) is the actor MLP of
``hdmpjax.rl.networks`` applied to ``[s]``.
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct
from jax import Array


@struct.dataclass
class RBFBasis:
    """Centres and widths of ``N`` Gaussians in phase space."""

    centres: Array  # (N,)
    widths: Array  # (N,)


def make_basis(num_basis: int, alpha: float, overlap: float = 0.5) -> RBFBasis:
    """Basis evenly spaced in time; neighbouring Gaussians cross at height ``overlap``.

    ``h_i = -ln(overlap) / (c_{i+1} - c_i)^2``, the last width repeats its neighbour's.
    """
    if num_basis < 2:
        raise ValueError(f"need at least 2 basis functions, got {num_basis}")
    centres = jnp.exp(-alpha * jnp.linspace(0.0, 1.0, num_basis))
    gaps = jnp.diff(centres)
    widths = -jnp.log(overlap) / gaps**2
    widths = jnp.concatenate([widths, widths[-1:]])
    return RBFBasis(centres=centres, widths=widths)


def features(basis: RBFBasis, s: Array) -> Array:
    """Normalised, phase-gated features ``s psi_i(s) / sum_j psi_j(s)``, shape (N,)."""
    psi = jnp.exp(-basis.widths * (s - basis.centres) ** 2)
    return s * psi / (jnp.sum(psi) + 1e-10)


def rbf_forcing(basis: RBFBasis, weights: Array, s: Array) -> Array:
    """Forcing term ``f(s)`` for weights of shape (D, N); returns (D,)."""
    return weights @ features(basis, s)
