# The README's commands. Everything installs into .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
# torch first, pinned: the CPU build of this version is what the project is tested with.
TORCH := torch==2.13.0
STAMP := $(VENV)/.installed

.PHONY: studio test lint format bench wheel-check guide robots results clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet $(TORCH)
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $(STAMP)

# Optional: real robot models (example-robot-data's URDFs, ALOHA's MJCF from gym-aloha, whose
# own dependencies would pin an older MuJoCo, so it comes without them). Tests that need them
# run where they are installed; CI installs them.
robots: $(STAMP)
	$(BIN)/pip install --quiet -e ".[dev,robots]"
	$(BIN)/pip install --quiet --no-deps gym-aloha==0.1.5

studio: $(STAMP)
	$(BIN)/vmp-studio serve

# Browser tests drive Debian's Chromium; the script installs it once (apt-get). loadgroup: the
# tests on a Ray head (tests/conftest.py) share one xdist worker, so one head starts.
test: $(STAMP)
	scripts/install-chromium
	$(BIN)/python -m pytest -n 2 --dist loadgroup

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

# The wheel, installed without -e into a fresh venv, serves the landing page, skills and a scene.
wheel-check: $(STAMP)
	$(BIN)/python scripts/check_wheel.py

# The user guide's pictures (static/guide/), taken by the browser tests as they run, one at a time.
guide: $(STAMP)
	scripts/install-chromium
	VMP_GUIDE_SHOTS=static/guide $(BIN)/python -m pytest tests/browser -p no:xdist -q

# The results page (docs/results.md): runs every experiment missing from docs/results at full size
# (hours on 2 cores), then writes the page from the runs' results.json.
results: $(STAMP)
	$(BIN)/vmp-studio results --run

bench: $(STAMP)
	$(BIN)/vmp-studio bench engine

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
