PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
RESULTS ?= results

.PHONY: venv test reproduce lint bench docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test,stonesoup,gym,fast]'
	touch $@

venv: $(VENV)/.installed

$(VENV)/.docs-installed: $(VENV)/.installed pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $@

# lint-imports: the layer rule of docs/architecture.md ([tool.importlinter] in pyproject.toml).
# The tests run in two processes (pytest-xdist; a test file stays in one process, so its
# numba compiles are shared by its tests; numba's disk cache serves the other process).
TEST_WORKERS ?= 2
test: venv
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

reproduce: venv
	$(BIN)/uavisac reproduce --out $(RESULTS)

lint: venv
	$(BIN)/ruff check src tests benchmarks

bench: venv
	$(BIN)/python benchmarks/bench_engine.py
	$(BIN)/python benchmarks/bench_sweep.py
	$(BIN)/python benchmarks/design_gaps.py

# The documentation site into docs/_build/html, warnings as errors; executes the tutorials
# (again only when one changed). The API stubs are regenerated every time, so a removed
# module leaves no stale page behind.
docs: $(VENV)/.docs-installed
	rm -rf docs/api
	$(BIN)/sphinx-build -b html -W --keep-going docs docs/_build/html
	$(BIN)/python docs/check_api.py

clean:
	rm -rf $(VENV) $(RESULTS) .pytest_cache .import_linter_cache docs/_build docs/api docs/auto_tutorials
