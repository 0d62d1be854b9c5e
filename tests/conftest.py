"""Strict JAX settings for every test (diffrax style): rank promotion raises, CPU only.

XLA's persistent compilation cache is on for the test session (a fresh folder per session, so
no result carries over between runs): the MJX episodes of the pick-and-place pipeline compile
once for training and are reused by ``hdmpjax eval`` of the same run, which halves that test.
"""

import os
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_compilation_cache_dir", tempfile.mkdtemp(prefix="hdmpjax-xla-cache-"))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 2.0)

LONGEST_FIRST = ("test_pickplace.py", "test_pickplace_case2.py")
"""The two tiny MJX pick-and-place runs (5-7 min each on 2 CPU cores). Collected first, with
``--no-loadscope-reorder`` (Makefile), xdist's ``loadfile`` hands one to each worker at the start
and the short files fill in beside them. Reordered by test count they ran last, side by side:
a clean-clone ``.ci/run`` took 18 min 55 s that way and 13 min 18 s / 14 min 40 s this way
(2 cores); 13 min 14 s and 14 min 35 s with session 8's 146 tests (pickplace 504-551 s and
case 2 423-474 s of it, one per worker; ``make test`` prints the 15 slowest)."""


def pytest_collection_modifyitems(items):
    items.sort(key=lambda item: item.path.name not in LONGEST_FIRST)  # stable: the rest keep order
