# Two entry points: `make demo` and `make test`. Each bootstraps .venv here.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test urdf bench docs

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/gaitstop stabilize --robot rabbit --scenario hard --duration 30 --stop-on-convergence --out out
	@echo "figures, time series and summary are in out/"

test: $(STAMP)
	$(BIN)/ruff check src tests scripts examples
	$(BIN)/python -m pytest

docs: $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[docs]"
	$(BIN)/python -m sphinx -W --keep-going -q -b html docs docs/_build/html
	@echo "API reference: docs/_build/html/index.html"

urdf: $(STAMP)
	$(BIN)/python scripts/build_urdf.py

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[bench]"
	$(BIN)/python scripts/bench_model.py
	$(BIN)/python scripts/bench_ddp.py
	$(BIN)/python scripts/bench_stabilize.py
	$(BIN)/python scripts/bench_sweep.py
	$(BIN)/python scripts/bench_kd.py
