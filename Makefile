# Two commands for a fresh machine:  `make demo` (main job) and `make test`.
# Each sets up what it needs first; a second run reinstalls nothing.
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= outputs
STAMP := $(VENV)/.deductive-fold-installed

.PHONY: setup demo test bench domains clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt tools/setup-system.sh
	bash tools/setup-system.sh
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev,cluster]'
	touch $@

demo: setup
	$(BIN)/deductive-fold demo --out-dir $(OUT)

test: setup
	$(BIN)/python -m pytest

bench: setup
	for b in benchmarks/*.py; do $(BIN)/python $$b || exit 1; done

domains: setup
	$(BIN)/deductive-fold domain --operators bundled --out-dir domains/cloth_folding

clean:
	rm -rf $(OUT) .pytest_cache
