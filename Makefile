# `make demo` runs the planner's built-in demo; `make test` runs lint, types and the whole suite.
# Both create (or reuse) a local virtual environment in .venv and install what they need.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint docs figures clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/flatpush demo

figures: $(STAMP)
	$(BIN)/flatpush figures -o flatpush-figures/

# the documentation site, built strictly (any warning fails) into ./site
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

lint: $(STAMP)
	$(BIN)/ruff check src tests bench
	$(BIN)/ruff format --check src tests bench
	$(BIN)/mypy

# one worker per core; a file's tests share a worker, so each module's fixtures are computed once
test: lint
	MPLBACKEND=Agg $(BIN)/python -m pytest -q -n auto --dist loadfile src tests

clean:
	rm -rf $(VENV) site flatpush-figures flatpush-demo .pytest_cache .mypy_cache .ruff_cache
