PY ?= python
EXP ?= pickplace
SET ?=
TEST_WORKERS ?= 2
# The warp extra (MJX-Warp's warp-lang, ~150 MB) where an NVIDIA GPU is visible: on a GPU the
# default env.impl=auto steps MuJoCo Warp, ~2.4x MJX-JAX's training iteration (docs/BENCHMARKS.md).
EXTRAS ?= dev,render$(shell nvidia-smi -L >/dev/null 2>&1 && echo ,warp)

.PHONY: install lint fmt test test-all bench train

install:
	$(PY) -m pip install -e ".[$(EXTRAS)]"

lint:
	ruff check . && ruff format --check .

fmt:
	ruff format . && ruff check --fix .

test:
	JAX_PLATFORMS=cpu $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder --durations=15 -m "not slow and not gpu" tests

test-all:
	$(PY) -m pytest -q tests

bench:
	$(PY) experiments/benchmark.py --out runs/bench.json

train:
	$(PY) -m hdmpjax train $(EXP) $(SET)
