PY ?= python
EXP ?= pickplace
SET ?=
TEST_WORKERS ?= 2

.PHONY: install lint fmt test test-all bench train

install:
	$(PY) -m pip install -e ".[dev,render]"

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
