# Quick start:  make demo   |   make test
# Both create .venv from PyPI on first use (ROS 2 Jazzy comes as wheels).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
MSGS   := $(wildcard contact_state_msgs/msg/*.msg contact_state_msgs/srv/*.srv) \
          contact_state_msgs/CMakeLists.txt contact_state_msgs/package.xml scripts/build_interfaces.py

.PHONY: demo test lint bench bench-long colcon venv clean

venv: $(STAMP)

# The ~200 wheels go in with uv, itself from PyPI, byte-compiled as pip does (about 20 s against pip's
# 65 s on a fresh clone here; the same versions and files).  uv does not read pip.conf: `make venv INSTALLER=pip` uses pip (its
# index settings) instead, as does a machine where uv cannot be installed.  Then the interface
# package's C build and the input loop's numba compile run side by side (neither needs the other).
INSTALLER ?= uv
PIP       := $(BIN)/python -m pip install --quiet --disable-pip-version-check
UV        := $(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python

$(STAMP): requirements/run.txt requirements/test.txt requirements/colcon.txt setup.py package.xml $(MSGS)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	if test "$(INSTALLER)" = uv && $(PIP) uv; then $(UV) -r requirements/test.txt && $(UV) --no-deps -e .; \
	else $(PIP) -r requirements/test.txt && $(PIP) --no-deps -e .; fi
	$(BIN)/python scripts/build_interfaces.py contact_state_msgs --build-dir $(VENV)/build/contact_state_msgs & build=$$!; \
	$(BIN)/python -m contact_state_estimator.ros.compiled_input config/tasks/block_in_corner.yaml; warm=$$?; \
	wait $$build && test $$warm = 0
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/contact_state_demo --params-file config/params/block_in_corner_mini45.yaml

# The suite runs on one worker more than there are cores (pytest-xdist; each worker its own ROS_DOMAIN_ID,
# see test/conftest.py): a sixth of its test time is waiting (for DDS discovery, a node's start, a
# benchmark's idle end), which the extra worker fills.  `make test PYTEST_WORKERS=0` runs it in one process.
PYTEST_WORKERS ?= $(shell echo $$(( $$(nproc) + 1 )))

# The package's and the benchmarks' bytecode is written first: the suite starts a few hundred Python
# processes, each of which would otherwise compile them again where PYTHONDONTWRITEBYTECODE is set.
test: $(STAMP)
	$(BIN)/python -m compileall -q contact_state_estimator benchmarks
	$(BIN)/python -m pytest -q -n $(PYTEST_WORKERS) --maxprocesses 4 --dist loadgroup --durations=30

# Every section with short runs (about 11 minutes on two cores); bench-long: full counts and the soaks (~2 h).
bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py

bench-long: $(STAMP)
	$(BIN)/python benchmarks/bench.py --long

lint: $(STAMP)
	$(BIN)/ruff check contact_state_estimator test setup.py docs benchmarks scripts launch
	$(BIN)/mypy contact_state_estimator

# Both packages built with colcon against the wheels, into ./ws (docs/development.md).
colcon: $(STAMP)
	scripts/colcon_build.sh ws

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache .ruff_cache
