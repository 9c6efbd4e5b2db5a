# The whole workflow: `make fly` and `make test` set everything up on a fresh machine.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-dev
MISSION ?= missions/sim-moving-1ms.yaml

.PHONY: fly test sitl-test sitl-table head-to-head lint typecheck bench campaign clean install

$(BIN)/python:
	@echo "make: creating $(VENV) (first run only)"
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# pip is quiet (its output runs to hundreds of lines); these lines say what the minute goes on
$(STAMP): pyproject.toml | $(BIN)/python
	@echo "make: installing lander and its dependencies into $(VENV) (first run: about a minute)"
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@echo "make: compiling perception's kernels for this machine (once: about 15 s)"
	$(BIN)/python -m lander.perception.warm
	touch $(STAMP)
	@echo "make: $(VENV) is ready"

install: $(STAMP)

fly: $(STAMP)
	$(BIN)/lander fly --config $(MISSION)

# Two workers, whole files to each (module fixtures stay in one process): most of the suite is
# real-time flights against the fake vehicle, waiting on its clock more than on the CPU.
test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

# Whole flights against the real autopilots (real time, ~10 min): PX4_SITL and ARDUPILOT_SITL name
# the SITL folders (../shared/sitl/px4 and ../shared/sitl/ardupilot here, or builds of your own).
sitl-test: $(STAMP)
	@missing=""; for v in PX4_SITL ARDUPILOT_SITL; do [ -n "$$(printenv $$v)" ] || missing="$$missing $$v"; done; \
	if [ -n "$$missing" ]; then echo "sitl-test: set$$missing (folders of PX4 SITL with bin/px4 and etc/, ArduCopter SITL with bin/arducopter), e.g. PX4_SITL=../shared/sitl/px4 ARDUPILOT_SITL=../shared/sitl/ardupilot make sitl-test" >&2; exit 2; fi
	$(BIN)/python -m pytest -q -m sitl tests/sitl

# The sim-to-SITL table of docs/results.md: 10 flights per scenario and autopilot (about an hour).
sitl-table: $(STAMP)
	$(BIN)/python bench/sitl_table.py --flights 10

# Offboard against delegate mode on both SITLs (docs/delegate.md): 10 flights of each of 21
# configurations (PX4's pad at rest a third way, navigating on the pad), fresh boot each, real
# time (about 6 hours; resumable, FLIGHTS=3 for a first look).
FLIGHTS ?= 10
head-to-head: $(STAMP)
	$(BIN)/python bench/head_to_head.py --flights $(FLIGHTS)

lint: $(STAMP)
	$(BIN)/ruff check lander tests bench
	$(BIN)/ruff format --check lander tests bench

typecheck: $(STAMP)
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python bench/run.py

# Every shipped mission, 20 seeds each (campaigns/shipped.yaml), into runs/campaign-<revision>:
# resumable, then its report.  Compare two: lander campaign compare runs/campaign-A runs/campaign-B
CAMPAIGN ?= campaigns/shipped.yaml
CAMPAIGN_OUT ?= runs/campaign-$(shell git rev-parse --short HEAD 2>/dev/null || echo local)
campaign: $(STAMP)
	$(BIN)/lander campaign run $(CAMPAIGN) --out $(CAMPAIGN_OUT)
	$(BIN)/lander campaign report $(CAMPAIGN_OUT)

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
