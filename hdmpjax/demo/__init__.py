"""Demonstrations: the validated `Demonstration` type, CSV / NPZ files, synthetic generators."""

from hdmpjax.demo.demonstration import (
    MIN_SAMPLES,
    DemoError,
    Demonstration,
    from_arrays,
    validate,
)
from hdmpjax.demo.files import load_demo, save_demo

_GENERATORS = (
    "equal_height_lift",
    "min_jerk",
    "poor_detour",
    "viapoint_line",
    "write_default_demos",
)


def __getattr__(name: str) -> object:
    # Generators load lazily, so `python -m hdmpjax.demo.generators` runs without a
    # double-import warning.
    if name in _GENERATORS:
        from hdmpjax.demo import generators

        return getattr(generators, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "MIN_SAMPLES",
    "DemoError",
    "Demonstration",
    "equal_height_lift",
    "from_arrays",
    "load_demo",
    "min_jerk",
    "poor_detour",
    "save_demo",
    "validate",
    "viapoint_line",
    "write_default_demos",
]
