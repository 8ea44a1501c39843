# The README's two commands: `make demo` (the paper's experiments) and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench figures mutation mutation-sample clean

# The install says what it does while it does it: one line per step, then pip's own
# lines (what it collects and installs). It runs once; later `make test` runs go
# straight to the checks.
PIP := $(BIN)/python -m pip --disable-pip-version-check
PIP_SHOW := --progress-bar on --no-color

$(BIN)/python:
	@echo "make: creating the virtual environment $(VENV)/ with $(PYTHON)"
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	@echo "make: [1/2] upgrading pip in $(VENV)/"
	$(PIP) install $(PIP_SHOW) --upgrade pip
	@echo "make: [2/2] installing opfric (editable) with its dependencies (pin, numba, numpy,"
	@echo "      scipy, matplotlib, meshcat, example-robot-data) and its dev tools (pytest,"
	@echo "      hypothesis, ruff, mypy): a minute or two the first time"
	$(PIP) install $(PIP_SHOW) -e ".[dev]"
	@touch $(STAMP)
	@echo "make: installed; now running the target"

demo: $(STAMP)
	$(BIN)/opfric reproduce --out out

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

test: lint
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/opfric bench

figures: $(STAMP)
	$(BIN)/opfric reproduce --out docs/figures --no-data

# Mutation testing (docs/mutation.md), not part of `make test` or CI: hours on 2 cores.
# mutmut keeps its results in mutants/ and resumes where it stopped; `rm -rf mutants` starts
# afresh. MUTANTS='opfric.friction.*' runs only the mutants whose names match.
MUTATION_STAMP := $(VENV)/.mutation-installed
MUTATION_JOBS ?= 2

$(MUTATION_STAMP): $(STAMP)
	@echo "make: installing mutmut (the 'mutation' extra) into $(VENV)/"
	$(PIP) install $(PIP_SHOW) -e ".[mutation]"
	@touch $(MUTATION_STAMP)

mutation: $(MUTATION_STAMP)
	nice -n 15 $(BIN)/mutmut run --max-children $(MUTATION_JOBS) $(MUTANTS)
	$(BIN)/python benchmarks/mutation_report.py

# A random sample instead (docs/mutation.md): SAMPLE mutants per area drawn with SEED from
# mutants/ (a first `make mutation`, stopped with Ctrl-C once it runs mutants, makes it).
SAMPLE ?= 100
SEED ?= 2026

mutation-sample: $(MUTATION_STAMP)
	@test -d mutants/src || { echo "make: no mutants/ yet: start 'make mutation' once"; exit 2; }
	$(BIN)/python benchmarks/mutation_report.py --draw $(SAMPLE) --seed $(SEED) > mutants/sample.txt
	nice -n 15 $(BIN)/mutmut run --max-children $(MUTATION_JOBS) $$(cat mutants/sample.txt)
	$(BIN)/python benchmarks/mutation_report.py --only mutants/sample.txt

clean:
	rm -rf $(VENV) out mutants .pytest_cache .mypy_cache .ruff_cache
