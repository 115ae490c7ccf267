# The two commands of the README: `make demo` (set up + main job) and `make test` (set up + tests).
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl
export PYTHONHASHSEED ?= 0
export HF_HUB_OFFLINE := 1
export TRANSFORMERS_OFFLINE := 1
export TOKENIZERS_PARALLELISM := false

.PHONY: setup demo test test-slow check lint bench-quick clean lock
setup:
	@bash scripts/setup.sh

# First run: seed the memory bank with real rollouts (a few minutes; later runs skip what is stored).
demo: setup
	$(VENV)/bin/roboharness memory seed
	$(VENV)/bin/roboharness demo

# The checks run first: they take a few minutes at most (mypy from a cold cache is the longest), and a
# broken layer or type fails before the long suites.
test: setup check
	$(PY) -m pytest -m "not slow" $(PYTEST_ARGS)

test-slow: setup
	$(PY) -m pytest -m slow $(PYTEST_ARGS)

check: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports --no-cache
	$(VENV)/bin/mypy server bridge tools agent core sim memory_store policies lab cli
	# a tool's schema changed without its snapshot (tests/tools/snapshots) fails here, not only in CI
	$(PY) -m pytest -q -p no:cacheprovider tests/tools/test_registry.py -k snapshot

lint: check

bench-quick: setup
	$(VENV)/bin/roboharness bench all --quick

clean:
	rm -rf bench-results .pytest_cache

lock:
	{ head -2 requirements/lock.txt; $(PY) -m pip freeze | grep -v -E '^(-e|roboharness|libero==)|file://'; } > requirements/lock.tmp
	mv requirements/lock.tmp requirements/lock.txt
