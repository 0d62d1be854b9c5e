"""Strict JAX settings for every test (diffrax style): rank promotion raises, CPU only.

XLA's persistent compilation cache is on for the test session (a fresh folder per session, so
no result carries over between runs): the MJX episodes of the pick-and-place pipeline compile
once for training and are reused by ``hdmpjax eval`` of the same run, which halves that test.
"""

import os
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# The suite is compile-bound (tiny runs): XLA's CPU backend at -O0 compiles about 30 % faster
# (tests/test_faults.py's meta_dims test: 71 s -> 51 s on 2 cores); every tolerance still holds.
# Subprocesses (tests/test_resume.py) inherit it.
os.environ.setdefault("XLA_FLAGS", "--xla_backend_optimization_level=0")

import jax  # noqa: E402

jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_compilation_cache_dir", tempfile.mkdtemp(prefix="hdmpjax-xla-cache-"))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 2.0)

LONGEST_FIRST = (
    "test_resume.py",
    "test_ur3_env.py",
    "test_exploration.py",
    "test_reach.py",
    "test_user_demo.py",
)
"""The longest files of ``make test`` (1.5-5 min each on 2 cores), collected first: with
``--no-loadscope-reorder`` (Makefile) xdist's ``loadfile`` hands them out at the start and the
short files fill in beside them. The MJX pick-and-place runs are ``slow`` (``make test-all``)."""


def pytest_collection_modifyitems(items):
    items.sort(key=lambda item: item.path.name not in LONGEST_FIRST)  # stable: the rest keep order
