# pickbench: `make repro` runs the pipeline, `make test` the tests; both set up .venv first if needed.
# The first supported Python the machine has (3.11 to 3.13).
PYTHON ?= $(firstword $(shell command -v python3.11 python3.12 python3.13 2>/dev/null))
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup repro test params bench sweeps trunk-seeds record-lock clean-venv

setup: $(STAMP)

# Reinstalls only when pyproject.toml changed (or the venv is missing or not a supported Python). The test and
# ray extras come with it: `make test` needs them (pytest; the pools on a local Ray instance), the pipeline does not.
$(STAMP): pyproject.toml
	@if [ -z "$(PYTHON)" ]; then echo "make setup: no python3.11, python3.12 or python3.13 on PATH" >&2; exit 1; fi
	@if [ ! -x $(BIN)/python ] || ! $(BIN)/python -c 'import sys; assert (3, 11) <= sys.version_info[:2] <= (3, 13)' 2>/dev/null; then \
		rm -rf $(VENV) && $(PYTHON) -m venv $(VENV); fi
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test,ray]'
	@touch $(STAMP)

# `dvc repro $(ARGS)`, its wall time recorded for make bench (tools/repro.py).
repro: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m tools.repro $(ARGS)

test: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m pytest

params: setup
	$(BIN)/python -m pickbench.core.params $(OVERRIDES)

bench: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m tools.bench

# The guide_pick drift and 2.0 m sweeps as queued DVC experiments, then reports/sweeps/ (tools/sweeps.py).
sweeps: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m tools.sweeps run $(SWEEP)

# What the random trunks' draw adds: guide_pick on other trunk seeds, as queued DVC experiments
# (tools/trunk_seeds.py), then reports/sweeps/trunk_seeds.md.
trunk-seeds: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m tools.trunk_seeds run $(TRUNK_SEEDS)

# A change to pipeline code that changes no output: the tiny pipeline at BASE (main unless given) and in the
# working tree, side by side; if every stage's outputs agree, dvc.lock records the new code (tools/lock.py).
record-lock: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m tools.lock prove $(or $(BASE),main)

clean-venv:
	rm -rf $(VENV)
