# Two commands do all the set-up on a fresh machine:
#   make run    create .venv if needed, start the rig on the paper's case,
#               serving rerun on 127.0.0.1
#   make test   create .venv if needed, run the whole test suite (in a random order;
#               its seed is in pytest's header: make test SEED=N repeats that order)
#
# DDS discovery stays on this machine unless you already chose otherwise
# (see the README, "Networking").

SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CONFIG ?= config/paper_jis6306.yaml
ARGS ?=
PYTEST_ARGS ?=
# The suite runs in a random order (modules shuffled, and the tests within each), so an
# order dependence shows; SEED=N repeats the order a run printed.
SEED ?=
ORDER := --random-order-bucket=module $(if $(SEED),--random-order-seed=$(SEED))

export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
# The ROS wheels install their ament index into the venv.
export AMENT_PREFIX_PATH ?= $(abspath $(VENV))
export PYTHONDONTWRITEBYTECODE ?=

.PHONY: run test test-stress docs bench mutation venv aot clean

venv: $(STAMP)

# The kernel's ahead-of-time build (numba pycc, ~10 s when the kernel source changed, a
# check otherwise): start-up to the first block in ~0.1 s instead of ~0.5 s. Without a
# C compiler it says so and the JIT does the work.
aot: $(STAMP)
	@$(BIN)/python -m bearing_sim_ros.physics.aot >/dev/null || \
	    echo "warning: no ahead-of-time kernel; numba's JIT compiles it at first use"

$(STAMP): requirements.txt requirements-ros.txt setup.py
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements-ros.txt -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	@$(BIN)/rerun analytics disable >/dev/null 2>&1 || true
	@touch $@

RERUN_PORT ?= 9876
RERUN_WEB_PORT ?= 9090

run: aot
	$(BIN)/bearing_sim_node --ros-args --params-file $(CONFIG) \
	    -p rerun:=serve -p rerun_port:=$(RERUN_PORT) -p rerun_web_port:=$(RERUN_WEB_PORT) $(ARGS)

# BEARING_SIM_NO_AOT=1 make test runs the suite on numba's JIT instead of the
# ahead-of-time kernel (the other path a user may take).
test: aot
	$(if $(BEARING_SIM_NO_AOT),,BEARING_SIM_REQUIRE_AOT=1) $(BIN)/python -m pytest $(ORDER) $(PYTEST_ARGS)

# The suite under CPU load: two busy processes against it, the suite at nice 2 (not part
# of make test; see test/stress.py). Waits scale from the machine's measured slowness.
HOGS ?= 2
test-stress: aot
	BEARING_SIM_REQUIRE_AOT=1 $(BIN)/python test/stress.py --hogs $(HOGS) -- $(ORDER) $(PYTEST_ARGS)

# The documentation site (docs/, Sphinx with myst-parser and sphinx-gallery) into
# docs/_build/html, warnings as errors; the gallery's examples run as it builds.
# Links are checked against the pages and files here; nothing is fetched.
DOCS_STAMP := $(VENV)/.docs-installed
$(DOCS_STAMP): requirements-docs.txt $(STAMP)
	$(BIN)/python -m pip install --quiet -r requirements-docs.txt
	@touch $@

docs: aot $(DOCS_STAMP)
	$(BIN)/sphinx-build -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: open docs/_build/html/index.html"

# Mutation testing of the core (66 minutes on 2 cores; not part of make test).
# MODULES="bearing_sim_ros/io/blocks.py ..." limits it; results in mutation/RESULTS.md.
MODULES ?=
LANES ?= 2
mutation: $(STAMP)
	$(BIN)/python -m pip install --quiet -r requirements-mutation.txt
	$(BIN)/python mutation/run.py --lanes $(LANES) $(MODULES)

bench: aot
	$(BIN)/python benchmarks/bench_offline.py

clean:
	rm -rf $(VENV) build install log .pytest_cache
	find bearing_sim_ros -name '_*_aot_*.so' -delete
