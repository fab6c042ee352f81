# Two commands on a fresh clone: `make demo` (install + the main job), `make test`
# (install + the whole test suite). Each sets up its own virtual environment.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test test-mjx test-warp test-browser install lint bench reports friction-law clean \
  notebook

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/amaps-mj demo --force

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n 2 -q

# The MJX engine's tests (amaps_mj/engines/mjx.py): the mjx extra (mujoco-mjx, jax; CPU),
# then the tests that need it. One compile of the MJX step per model, about 10 s each,
# and one of the batched step (tests/test_mjx_batch.py: width 2).
test-mjx: $(STAMP)
	$(BIN)/pip install --quiet -e ".[test,mjx]"
	$(BIN)/python -m pytest -p no:xdist -q tests/test_mjx_engine.py tests/test_mjx_batch.py \
	  tests/test_engines.py tests/test_validate_cli.py -k "mjx or contract"

# The Basilisk engine's tests (amaps_mj/engines/basilisk.py): the basilisk extra (bsk, a
# 73 MB wheel, about 1 min to install), then the tests that need it (about 30 s).
.PHONY: test-basilisk report-basilisk
test-basilisk: $(STAMP)
	$(BIN)/pip install --quiet -e ".[test,basilisk]"
	$(BIN)/python -m pytest -p no:xdist -q tests/test_basilisk_engine.py \
	  tests/test_engines.py -k "basilisk or contract"

# Basilisk beside MuJoCo (reports/validation/basilisk.md; one process, 6-9 min on 2 shared cores).
report-basilisk: $(STAMP)
	$(BIN)/pip install --quiet -e ".[basilisk]"
	$(BIN)/python -m amaps_mj.reports.basilisk

# Every installed engine on the same runs (reports/validation/cross-engine.md): the
# extras that install quickly, then the table (86 runs on 2 workers: 12 min on 2 shared
# cores at a load average of 5 with analytic, mujoco, mjx, basilisk, pinocchio).
.PHONY: report-cross-engine
report-cross-engine: $(STAMP)
	$(BIN)/pip install --quiet -e ".[basilisk,pinocchio,drake,mjx]"
	$(BIN)/python -m amaps_mj.reports.cross_engine --force

# The Pinocchio engine's tests (amaps_mj/engines/pinocchio.py): the pinocchio extra (pin,
# 383 MB; 47 to 69 s to install on a clean clone), then the tests that need it (~2 min).
.PHONY: test-pinocchio
test-pinocchio: $(STAMP)
	$(BIN)/pip install --quiet -e ".[test,pinocchio]"
	$(BIN)/python -m pytest -p no:xdist -q tests/test_pinocchio_engine.py \
	  tests/test_engines.py -k "pinocchio or contract"
# The Drake engine's tests (amaps_mj/engines/drake.py): the drake extra (drake 1.51.1 on
# Python 3.11, about 220 MB with Mosek, under a minute to install), then the tests that
# need it (about 1 min).
.PHONY: test-drake
test-drake: $(STAMP)
	$(BIN)/pip install --quiet -e ".[test,drake]"
	$(BIN)/python -m pytest -p no:xdist -q tests/test_drake_engine.py tests/test_engines.py \
	  tests/test_validate_drake.py -k "drake or contract"

# The Warp engine's tests (amaps_mj/engines/warp.py): the warp extra (mujoco-warp,
# warp-lang; CPU here), then the tests that need it. The first kernel compile takes 30 s to
# minutes and is cached (~/.cache/warp); later runs load it in seconds.
test-warp: $(STAMP)
	$(BIN)/pip install --quiet -e ".[test,warp]"
	$(BIN)/python -m pytest -p no:xdist -q tests/test_warp_engine.py tests/test_warp_batch.py \
	  tests/test_validate_warp.py tests/test_engines.py -k "warp or contract"

# The browser test of the web replay: Debian's Chromium (Playwright's own browser download
# is not needed), a Vulkan driver for headless screenshots, websockets to drive Chromium.
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
test-browser: $(STAMP)
	command -v chromium >/dev/null || \
	  ($(SUDO) apt-get update && $(SUDO) apt-get install -y chromium mesa-vulkan-drivers)
	$(BIN)/python -c "import websockets" 2>/dev/null || $(BIN)/pip install --quiet websockets
	$(BIN)/python -m pytest -p no:xdist -q -s tests/test_replay_browser.py tests/test_replay.py

# The example notebook executed in a Jupyter kernel, its outputs written into it (committed
# so): the notebook extra (nbclient, ipykernel, rerun-notebook), then nbclient's
# jupyter-execute; then the test that checks the committed outputs. About 20 s.
notebook: $(STAMP)
	$(BIN)/pip install --quiet -e ".[notebook]"
	$(BIN)/jupyter-execute --inplace --timeout=600 examples/theta_two_engines.ipynb
	$(BIN)/python -m pytest -p no:xdist -q tests/test_api.py -k notebook

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_analytic.py
	$(BIN)/python benchmarks/bench_mujoco.py
	$(BIN)/python benchmarks/bench_callback.py
	$(BIN)/python benchmarks/bench_sweeps.py
	$(BIN)/python benchmarks/bench_cold_start.py --baseline-ref fcd5d74 --out benchmarks/results/cold_start.md

reports: $(STAMP)
	$(BIN)/amaps-mj reproduce --out reports/paper --force
	$(BIN)/amaps-mj validate --out reports/validation --force
	$(BIN)/amaps-mj dampers --out reports/dampers --force

friction-law: $(STAMP)
	$(BIN)/amaps-mj friction-law --out reports/paper --force

# The validation against each release of MuJoCo, MJX and MuJoCo Warp (noxfile.py: one
# virtualenv per release, reused), then reports/validation/releases.md from the records in
# reports/validation/releases/. releases-newest: the newest release of each package in the
# package index (each port beside MuJoCo's newest), added to the records and the table.
.PHONY: releases releases-newest
releases: $(STAMP)
	$(BIN)/pip install --quiet -e ".[releases]"
	$(BIN)/nox -s validate_release validate_mjx validate_warp releases_table

releases-newest: $(STAMP)
	$(BIN)/pip install --quiet -e ".[releases]"
	$(BIN)/nox -s validate_newest releases_table

clean:
	rm -rf $(VENV) out .pytest_cache
