# Two commands on a fresh clone: `make demo` (install + the main job), `make test`
# (install + the whole test suite). Each sets up its own virtual environment.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test test-mjx test-browser install lint bench reports clean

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

# The MJX engine's tests (amaps_mj/engines/mjx.py): the mjx extra (mujoco-mjx, jax; CPU),
# then the tests that need it. One compile of the MJX step per model, about 10 s each.
test-mjx: $(STAMP)
	$(BIN)/pip install --quiet -e ".[test,mjx]"
	$(BIN)/python -m pytest -p no:xdist -q tests/test_mjx_engine.py \
	  tests/test_engines.py -k "mjx or contract"

# The browser test of the web replay: Debian's Chromium (Playwright's own browser download
# is not needed), a Vulkan driver for headless screenshots, websockets to drive Chromium.
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
test-browser: $(STAMP)
	command -v chromium >/dev/null || \
	  ($(SUDO) apt-get update && $(SUDO) apt-get install -y chromium mesa-vulkan-drivers)
	$(BIN)/python -c "import websockets" 2>/dev/null || $(BIN)/pip install --quiet websockets
	$(BIN)/python -m pytest -p no:xdist -q -s tests/test_replay_browser.py tests/test_replay.py

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_analytic.py
	$(BIN)/python benchmarks/bench_mujoco.py
	$(BIN)/python benchmarks/bench_callback.py

reports: $(STAMP)
	$(BIN)/amaps-mj reproduce --out reports/paper
	$(BIN)/amaps-mj validate --out reports/validation

# The validation against each MuJoCo release (noxfile.py: one virtualenv per release,
# reused), then reports/validation/releases.md from the records in out/releases/.
releases: $(STAMP)
	$(BIN)/pip install --quiet -e ".[releases]"
	$(BIN)/nox -s validate_release releases_table

clean:
	rm -rf $(VENV) out .pytest_cache
