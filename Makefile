# dessim: the two set-up commands are `make study` and `make test`.
# Both create .venv with the project installed if it is missing or stale.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PACKAGES := dessim planners studies

.PHONY: study test test-fast lint bench clean

$(STAMP): pyproject.toml setup.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

study: $(STAMP)
	$(BIN)/dessim study configs/dmax_sweep.yaml --force

lint: $(STAMP)
	$(BIN)/ruff check $(PACKAGES) tests benchmarks setup.py
	$(BIN)/ruff format --check $(PACKAGES) tests benchmarks setup.py
	$(BIN)/mypy
	$(BIN)/lint-imports --no-cache

test: lint
	$(BIN)/python -m pytest -q -n 2

# The inner loop: everything but the tests marked slow (under a minute on 2 cores).
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 -m 'not slow'

bench: $(STAMP)
	$(BIN)/python -m benchmarks

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis build dist
