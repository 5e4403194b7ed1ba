# Two commands on a fresh machine: `make demo` and `make test`. Both create .venv first.
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out
DEMO_SCENARIO ?= config/scenarios/fullstack_backward_obstacles.yaml
# all four paper scenarios by default; e.g. PAPER_ARGS='--scenarios forward_circle' for one
PAPER_ARGS ?=

.PHONY: venv test demo paper bound bench fields faults fullstack fullstack-realtime localization detection map clean

venv: $(VENV)/.installed

$(VENV)/.installed: requirements.txt setup.py pyproject.toml scripts/setup_venv.sh
	VENV=$(VENV) ./scripts/setup_venv.sh

test: venv
	$(BIN)/python -m pytest -q test

# the full stack on the default scenario: PyBullet + lidar + NDT + perception + NMPC, recorded
demo: venv
	$(BIN)/tt-bringup $(DEMO_SCENARIO) --out $(OUT)/demo --record
	$(BIN)/tt-bag-report $(OUT)/demo/bag

# the four full-stack scenarios, one after the other, and their table in the README
fullstack: venv
	$(BIN)/python -m evaluation.fullstack_table --out $(OUT)/fullstack --readme README.md

# the same, paced at wall-clock time (--realtime): real-time factor 1 and missed control deadlines
fullstack-realtime: venv
	$(BIN)/python -m evaluation.fullstack_table --realtime --out $(OUT)/fullstack_realtime --readme README.md

# the solver backends side by side (issue 6), table written into the README
bench: venv
	$(BIN)/tt-bench --readme README.md

# 20 seeded random obstacle fields, forward and backward (issue 7)
fields: venv
	$(BIN)/tt-fields --count 20 --out $(OUT)/fields/results.json --readme README.md

# the demo scenario under each fault (issue 7), table written into the README
faults: venv
	$(BIN)/python -m evaluation.fault_table --readme README.md

localization: venv
	$(BIN)/tt-localization-eval

detection: venv
	$(BIN)/tt-detection-eval

map: venv
	$(BIN)/tt-ndt-mapping

paper: venv
	$(BIN)/tt-paper --out $(OUT)/paper --readme README.md $(PAPER_ARGS)

bound: venv
	$(BIN)/tt-bound config/scenarios/forward_circle_paper_start.yaml
	$(BIN)/tt-bound config/scenarios/backward_circle_paper_start.yaml

clean:
	rm -rf $(OUT) .pytest_cache
