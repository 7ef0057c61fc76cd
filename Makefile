# quadvmc: two commands on a fresh machine.
#   make demo   installs quadvmc into .venv and reproduces the paper's section 5
#   make test   installs quadvmc with its dev tools into .venv and runs the tests
PYTHON ?= python3
VENV ?= .venv
BIN = $(VENV)/bin
OUT ?= results

.PHONY: demo test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml requirements.lock | $(BIN)/python
	$(BIN)/pip install --quiet -c requirements.lock -e .
	$(BIN)/quadvmc clear-cache
	touch $@

$(VENV)/.dev-installed: pyproject.toml requirements.lock | $(BIN)/python
	$(BIN)/pip install --quiet -c requirements.lock -e ".[dev]"
	$(BIN)/quadvmc clear-cache
	touch $@ $(VENV)/.installed

demo: $(VENV)/.installed
	$(BIN)/quadvmc reproduce --out $(OUT) --force

test: $(VENV)/.dev-installed
	$(BIN)/quadvmc clear-cache
	$(BIN)/python -m pytest

lint: $(VENV)/.dev-installed
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/ruff format --check src tests benchmarks examples
	$(BIN)/mypy

bench: $(VENV)/.dev-installed
	$(BIN)/python benchmarks/kinematics.py
	$(BIN)/python benchmarks/closed_loop.py
	$(BIN)/python benchmarks/render.py
	$(BIN)/python benchmarks/bench_engine.py

clean:
	rm -rf $(VENV) $(OUT) runs bench
