# Two commands on a fresh machine: `make demo` and `make test`. Both create .venv first.
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out
# each result target writes its report here (command, machine, date at the top)
REPORTS ?= docs/results
DEMO_SCENARIO ?= config/scenarios/fullstack_backward_obstacles.yaml
# all four paper scenarios by default; e.g. PAPER_ARGS='--scenarios forward_circle' for one
PAPER_ARGS ?=

.PHONY: venv test test-slow demo paper trailers bound bench bench-start bench-stack fields goals tight reference courses rates fullstack-goals fullstack-nav2 faults moving transients fullstack fullstack-realtime fullstack-record localization detection map clean

venv: $(VENV)/.installed

$(VENV)/.installed: requirements.txt requirements-acados.txt setup.py pyproject.toml scripts/setup_venv.sh scripts/build_interfaces.sh \
		interfaces/build-requirements.txt $(wildcard interfaces/*/msg/*.msg interfaces/*/action/*.action)
	VENV=$(VENV) ./scripts/setup_venv.sh

# two workers: the suite is mostly single-threaded processes; each worker takes its own block of
# ROS domain ids (test/rostest.py), so a second test run on the machine does not meet this one
TEST_WORKERS ?= 2

test: venv
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) test

# the tests the default run leaves out (marked slow: IPOPT's forward obstacle mission, long missions of
# backends other than the defaults, the simulated stack under the real launch_ros)
test-slow: venv
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) test -m slow

# the full stack on the default scenario: PyBullet + lidar + NDT + perception + NMPC, recorded
demo: venv
	$(BIN)/tt-bringup $(DEMO_SCENARIO) --out $(OUT)/demo --record
	$(BIN)/tt-bag-report $(OUT)/demo/bag

# the report targets are suites of tt-batch (config/suites/); --fresh: measured anew each time
# (without it, a second run resumes and skips the cases already in OUT/<suite>/results.jsonl)
BATCH = $(BIN)/tt-batch --fresh --report $(REPORTS)

# the four full-stack scenarios, one after the other: docs/results/fullstack.md
fullstack: venv
	$(BATCH) config/suites/fullstack.yaml --out $(OUT)/fullstack

# goal poses sent on /goal_pose to the full stack in the empty yard (a sideways goal, a bay under auto):
# docs/results/fullstack-goals.md
fullstack-goals: venv
	$(BATCH) config/suites/fullstack_goals.yaml --out $(OUT)/fullstack_goals

# the same goals as navigate_to_pose action goals, re-sent every second (a Nav2 client):
# docs/results/fullstack-nav2.md
fullstack-nav2: venv
	$(BATCH) config/suites/fullstack_nav2.yaml --out $(OUT)/fullstack_nav2

# the same, paced at wall-clock time (--realtime): real-time factor 1 and missed control deadlines
fullstack-realtime: venv
	$(BATCH) config/suites/fullstack_realtime.yaml --out $(OUT)/fullstack_realtime

# the same, each run recording a rosbag2 (--record): docs/results/fullstack-record.md
fullstack-record: venv
	$(BATCH) config/suites/fullstack_record.yaml --out $(OUT)/fullstack_record

# the solver backends side by side, a control step broken down, the route solvers side by side, how
# the costs grow: docs/results/bench.md, step.md, route.md, scaling.md
bench: venv
	$(BIN)/tt-bench --report $(REPORTS)
	$(BIN)/tt-bench-step --report $(REPORTS)
	$(BIN)/tt-bench-route --report $(REPORTS)
	$(BIN)/tt-bench-scaling --stack --report $(REPORTS)

# the planner's problems built or loaded from serialised copies, and its start in the full stack:
# docs/results/start.md
bench-start: venv
	$(BIN)/tt-bench-start --report $(REPORTS)

# the four full-stack scenarios, twice on each rclpy executor, and each node's algorithm alone on the
# runs' inputs (about 20 min): docs/results/stack.md
bench-stack: venv
	$(BIN)/tt-bench-stack --report $(REPORTS)

# 200 seeded random obstacle fields per direction (about 40 min on 2 cores): docs/results/fields.md
fields: venv
	$(BATCH) config/suites/fields.yaml --out $(OUT)/fields

# 500 seeded random goal poses, forward, backward and auto, 0-3 obstacles (about 40 min on 2 cores):
# docs/results/goals.md and goals.png
goals: venv
	$(BATCH) config/suites/goals.yaml --out $(OUT)/goals

# seeded tight-space goals (lane turns, bays between posts, parallel shifts), the paper vehicle and the
# two-trailer preset (about 45 min on 2 cores): docs/results/tight.md
tight: venv
	$(BATCH) config/suites/tight.yaml --out $(OUT)/tight

# a fixed reference (40 goals, 20 fields, the paper's four scenarios headless, two full-stack missions
# in lockstep; about 8 min): run before and after a change meant to keep behaviour, then
# python -m evaluation.compare BEFORE/results.jsonl $(OUT)/reference/results.jsonl
reference: venv
	$(BATCH) config/suites/reference.yaml --out $(OUT)/reference

# seeded random courses per vehicle preset, steering-only, on and off course: docs/results/courses.md
courses: venv
	$(BATCH) config/suites/courses.yaml --out $(OUT)/courses

# the demo scenario under each fault: docs/results/faults.md
faults: venv
	$(BATCH) config/suites/faults.yaml --out $(OUT)/faults

# path missions from starts off the steady state against the physical bound (about 6 min): docs/results/transients.md
transients: venv
	$(BIN)/tt-transients --report $(REPORTS)

# the paper's circles with control steps at 5 / 12.5 / 25 / 50 Hz, the OCP on an equal grid and on
# the paper's 0.2 s grid, side by side: docs/results/rates.md
rates: venv
	$(BIN)/python -m evaluation.rate_bench --report $(REPORTS)

# the moving-obstacle missions, headless and full stack (about 3 min): docs/results/moving.md
moving: venv
	$(BIN)/tt-moving --out $(OUT)/moving --report $(REPORTS)

localization: venv
	$(BIN)/tt-localization-eval --report $(REPORTS)

detection: venv
	$(BIN)/tt-detection-eval --report $(REPORTS)

map: venv
	$(BIN)/tt-ndt-mapping

# the paper's missions for two and three trailers, headless, and two through the full stack (about 12 min): docs/results/trailers.md
trailers: venv
	$(BIN)/python -m evaluation.trailers --out $(OUT)/trailers --report $(REPORTS)

paper: venv
	$(BIN)/tt-paper --out $(OUT)/paper --report $(REPORTS) $(PAPER_ARGS)

bound: venv
	$(BIN)/tt-bound config/scenarios/forward_circle_paper_start.yaml
	$(BIN)/tt-bound config/scenarios/backward_circle_paper_start.yaml

clean:
	rm -rf $(OUT) .pytest_cache
