# Two commands do all the set-up on a fresh machine:
#   make run    create .venv if needed, start the rig on the paper's case,
#               serving rerun on 127.0.0.1
#   make test   create .venv if needed, run the whole test suite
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

export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
# The ROS wheels install their ament index into the venv.
export AMENT_PREFIX_PATH ?= $(abspath $(VENV))
export PYTHONDONTWRITEBYTECODE ?=

.PHONY: run test bench mutation venv clean

venv: $(STAMP)

$(STAMP): requirements.txt requirements-ros.txt setup.py
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements-ros.txt -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	@$(BIN)/rerun analytics disable >/dev/null 2>&1 || true
	@touch $@

RERUN_PORT ?= 9876
RERUN_WEB_PORT ?= 9090

run: $(STAMP)
	$(BIN)/bearing_sim_node --ros-args --params-file $(CONFIG) \
	    -p rerun:=serve -p rerun_port:=$(RERUN_PORT) -p rerun_web_port:=$(RERUN_WEB_PORT) $(ARGS)

test: $(STAMP)
	$(BIN)/python -m pytest $(PYTEST_ARGS)

# Mutation testing of the core (66 minutes on 2 cores; not part of make test).
# MODULES="bearing_sim_ros/io/blocks.py ..." limits it; results in mutation/RESULTS.md.
MODULES ?=
LANES ?= 2
mutation: $(STAMP)
	$(BIN)/python -m pip install --quiet -r requirements-mutation.txt
	$(BIN)/python mutation/run.py --lanes $(LANES) $(MODULES)

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_offline.py

clean:
	rm -rf $(VENV) build install log .pytest_cache
