# Two commands do everything on a fresh machine (only python3, pip, make, gcc):
#   make report   set up .venv and write the paper report to reports/paper/
#   make test     set up .venv and run the import contracts, the linter, the type checker and the tests
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: test report bench clean

$(STAMP): setup.cfg pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/lint-imports
	$(BIN)/ruff check rinscov tests scripts
	$(BIN)/mypy
	$(BIN)/python -m pytest

report: $(STAMP)
	$(BIN)/rinscov report paper

bench: $(STAMP)
	$(BIN)/python scripts/bench.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis
