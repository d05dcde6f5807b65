# dessim: the two set-up commands are `make study` and `make test`.
# Both create .venv with the project installed if it is missing or stale.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PACKAGES := dessim planners policies studies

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
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup

# The inner loop: everything but the tests marked slow (under a minute on 2 cores).
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup -m 'not slow'

# The golden test under the machine's own BLAS kernel (the environment's choice unset),
# under two kernels that every x86-64 CPU has, and with NumPy's AVX-512 loops turned off
# (an AVX2-only CPU): no result may depend on the kernel or on NumPy's CPU dispatch
# (docs/architecture.md). `make test` ran it under the environment as it is.
GOLDEN := $(BIN)/python -m pytest -q tests/test_golden.py
test-kernels: $(STAMP)
	@echo "golden test under the machine's default BLAS kernel"
	env -u OPENBLAS_CORETYPE $(GOLDEN)
	@echo "golden test under OPENBLAS_CORETYPE=Prescott and Haswell"
	OPENBLAS_CORETYPE=Prescott $(GOLDEN)
	OPENBLAS_CORETYPE=Haswell $(GOLDEN)
	@echo "golden test without NumPy's AVX-512 loops"
	NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR" $(GOLDEN)

bench: $(STAMP)
	$(BIN)/python -m benchmarks

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis build dist
