# dessim: the two set-up commands are `make study` and `make test`.
# Both create .venv with the project installed if it is missing or stale.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PACKAGES := dessim planners studies

.PHONY: study test test-fast test-kernels lint bench clean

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

# The golden test under the machine's own BLAS kernel (the environment's choice unset)
# and under two kernels that every x86-64 CPU has: no result may depend on the kernel
# (docs/architecture.md). `make test` ran it under the environment as it is.
KERNELS := default Prescott Haswell
test-kernels: $(STAMP)
	for kernel in $(KERNELS); do \
		echo "golden test under the BLAS kernel: $$kernel"; \
		if [ $$kernel = default ]; then \
			env -u OPENBLAS_CORETYPE $(BIN)/python -m pytest -q -n 2 tests/test_golden.py || exit 1; \
		else \
			OPENBLAS_CORETYPE=$$kernel $(BIN)/python -m pytest -q -n 2 tests/test_golden.py || exit 1; \
		fi; \
	done

bench: $(STAMP)
	$(BIN)/python -m benchmarks

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis build dist
