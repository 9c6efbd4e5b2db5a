# The whole workflow: `make fly` and `make test` set everything up on a fresh machine.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-dev
MISSION ?= missions/sim-moving-1ms.yaml

.PHONY: fly test lint typecheck bench campaign clean install

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

fly: $(STAMP)
	$(BIN)/lander fly --config $(MISSION)

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check lander tests bench
	$(BIN)/ruff format --check lander tests bench

typecheck: $(STAMP)
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python bench/run.py

# Every mission in missions/, 20 seeds each: the success statistics reported on issues.
campaign: $(STAMP)
	$(BIN)/python bench/campaign.py --seeds 20

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
