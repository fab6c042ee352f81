# Two commands on a fresh clone: `make demo` (install + the main job), `make test`
# (install + the whole test suite). Each sets up its own virtual environment.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test install lint bench reports clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/amaps-mj demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n 2 -q

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_analytic.py
	$(BIN)/python benchmarks/bench_mujoco.py
	$(BIN)/python benchmarks/bench_callback.py

reports: $(STAMP)
	$(BIN)/amaps-mj reproduce --out reports/paper
	$(BIN)/amaps-mj validate --out reports/validation

clean:
	rm -rf $(VENV) out .pytest_cache
