# Two commands do everything on a fresh machine (only python3, pip, make, gcc):
#   make report   set up .venv and write the paper report to reports/paper/
#   make test     set up .venv and run the import contracts, the linter, the type checker and the tests
#   make test-floors  the import contracts and the tests in .venv-floors, every
#                 dependency at its declared minimum version (CI runs both)
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: test test-floors report bench clean

# One BLAS thread: the error models multiply 9..69-square matrices, where
# OpenBLAS threads only fight over the two cores (1.7x slower measured)
export OPENBLAS_NUM_THREADS ?= 1
# Test processes (pytest-xdist): the machine's two cores
TEST_JOBS ?= 2
PYTEST_JOBS := -n $(TEST_JOBS) --dist loadgroup

$(STAMP): setup.cfg pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/lint-imports
	$(BIN)/ruff check rinscov tests scripts
	$(BIN)/mypy
	$(BIN)/python -m pytest $(PYTEST_JOBS) --durations=20

# Every install_requires entry at exactly its floor (constraints/floors.txt);
# the test extras take what fits.
FLOORS_VENV := .venv-floors
FLOORS_BIN := $(FLOORS_VENV)/bin
FLOORS_STAMP := $(FLOORS_VENV)/.installed-stamp

$(FLOORS_STAMP): setup.cfg pyproject.toml constraints/floors.txt
	test -x $(FLOORS_BIN)/python || $(PY) -m venv $(FLOORS_VENV)
	$(FLOORS_BIN)/python -m pip install -q --upgrade pip
	$(FLOORS_BIN)/python -m pip install -q -c constraints/floors.txt -e '.[test]'
	touch $(FLOORS_STAMP)

# The tests marked slow (the wheel build and install) test packaging, not the
# libraries; they run in make test.
test-floors: $(FLOORS_STAMP)
	$(FLOORS_BIN)/lint-imports
	$(FLOORS_BIN)/python -m pytest $(PYTEST_JOBS) -m "not slow" --durations=20

report: $(STAMP)
	$(BIN)/rinscov report paper

bench: $(STAMP)
	$(BIN)/python scripts/bench.py

clean:
	rm -rf $(VENV) $(FLOORS_VENV) build *.egg-info .pytest_cache .hypothesis
