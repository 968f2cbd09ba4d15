# pickbench: `make repro` runs the pipeline, `make test` the tests; both set up .venv first if needed.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup repro test params bench sweeps clean-venv

setup: $(STAMP)

# Reinstalls only when pyproject.toml changed (or the venv is missing or not Python 3.11).
$(STAMP): pyproject.toml
	@if [ ! -x $(BIN)/python ] || ! $(BIN)/python -c 'import sys; assert sys.version_info[:2] == (3, 11)' 2>/dev/null; then \
		rm -rf $(VENV) && $(PYTHON) -m venv $(VENV); fi
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e .
	@touch $(STAMP)

repro: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/dvc repro

test: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m pytest

params: setup
	$(BIN)/python -m pickbench.params $(OVERRIDES)

bench: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m pickbench.bench

# The guide_pick drift and 2.0 m sweeps as queued DVC experiments, then reports/sweeps/ (pickbench/sweeps.py).
sweeps: setup
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m pickbench.sweeps run $(SWEEP)

clean-venv:
	rm -rf $(VENV)
