# Two entry points for a fresh clone: `make demo` (the main job) and `make test` (what CI runs).
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: setup build demo test test-fast bench clean

$(STAMP): requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip==24.3.1
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

setup: $(STAMP)

# the controllers' solved and compiled artefacts, into the cache (nothing to do when built):
# every controller of the paper's rig, and the T-NMPC of the second rig the tests run
build: $(STAMP)
	$(BIN)/furuta model build
	$(BIN)/furuta model build --plant qube_servo2 --controllers tnmpc

demo: build
	$(BIN)/furuta check
	$(BIN)/furuta campaign

test: build
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

# the unit tier alone: seconds, for your own loop
test-fast: $(STAMP)
	$(BIN)/python -m pytest -m unit -q

bench: $(STAMP)
	$(BIN)/furuta bench all

clean:
	rm -rf $(VENV)
