"""Geometry shared by the environments, tasks and runners: path length and the orientation vector.

The orientation vector of a unit quaternion (w, x, y, z) is its vector part taken with w >= 0:
the three orientation variables (q1, q2, q3) of the paper's 7-D option (x, y, z, q1, q2, q3, e).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jax import Array


def path_length(positions: np.ndarray) -> float:
    """Length [m] of a (T, D) polyline: the sum of its segment lengths."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(positions), axis=0), axis=-1)))


def quat_to_vector(quat: Array) -> Array:
    """(..., 4) unit quaternions (wxyz) to (..., 3) vector parts, the sign chosen so w >= 0."""
    return jnp.where(quat[..., :1] < 0, -quat, quat)[..., 1:]


def vector_to_quat(vector: Array) -> Array:
    """Inverse of ``quat_to_vector``: w = sqrt(1 - |v|^2), with |v| clipped to 1."""
    norm2 = jnp.sum(vector**2, axis=-1, keepdims=True)
    vector = vector / jnp.maximum(jnp.sqrt(norm2), 1.0)
    w = jnp.sqrt(jnp.maximum(1.0 - jnp.sum(vector**2, axis=-1, keepdims=True), 0.0))
    return jnp.concatenate([w, vector], axis=-1)
