# Two commands on a fresh machine: `make demo` and `make test`. Both create .venv first.
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out
DEMO_SCENARIO ?= config/scenarios/backward_circle.yaml
# the obstacle missions do not succeed yet (README, Status); PAPER_ARGS= runs all four
PAPER_ARGS ?= --scenarios forward_circle backward_circle

.PHONY: venv test demo paper bound clean

venv: $(VENV)/.installed

$(VENV)/.installed: requirements.txt setup.py pyproject.toml scripts/setup_venv.sh
	VENV=$(VENV) ./scripts/setup_venv.sh

test: venv
	$(BIN)/python -m pytest -q test

demo: venv
	$(BIN)/tt-headless $(DEMO_SCENARIO) --out $(OUT)/demo

paper: venv
	$(BIN)/tt-paper --out $(OUT)/paper --readme README.md $(PAPER_ARGS)

bound: venv
	$(BIN)/tt-bound config/scenarios/forward_circle_paper_start.yaml
	$(BIN)/tt-bound config/scenarios/backward_circle_paper_start.yaml

clean:
	rm -rf $(OUT) .pytest_cache
