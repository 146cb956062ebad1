PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
RESULTS ?= results

.PHONY: venv test reproduce lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test,stonesoup]'
	touch $@

venv: $(VENV)/.installed

test: venv
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest

reproduce: venv
	$(BIN)/uavisac reproduce --out $(RESULTS)

lint: venv
	$(BIN)/ruff check src tests benchmarks

bench: venv
	$(BIN)/python benchmarks/bench_engine.py
	$(BIN)/python benchmarks/bench_sweep.py
	$(BIN)/python benchmarks/design_gaps.py

clean:
	rm -rf $(VENV) $(RESULTS) .pytest_cache
