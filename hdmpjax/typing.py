"""Shape-documenting array annotations: ``Float[Array, "T 3"]`` reads like jaxtyping's but is
plain ``jax.Array`` at runtime (no extra dependency; shapes are checked by tests and chex)."""

from __future__ import annotations

import jax

Array = jax.Array


class _Annotated:
    """``Kind[Array, "shape"]`` -> ``jax.Array``; the subscript documents dtype kind and shape."""

    def __getitem__(self, item: object) -> type:
        return Array


Float = _Annotated()
Int = _Annotated()
Bool = _Annotated()
