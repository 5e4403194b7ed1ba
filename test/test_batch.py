"""tt-batch: suites expanded and checked before anything runs, cases in their own processes on the
local pool and on a local Ray instance, a crash and a wall timeout recorded as outcomes, resume."""

import io
import subprocess
import sys

import pytest
import yaml

from conftest import ROOT, SCENARIOS
from evaluation import batch
from evaluation.batch import BatchOptions, execute, load_suite, read_results
from evaluation.progress import Progress

BIN = ROOT / ".venv" / "bin"
SHORT = ROOT / "test" / "data" / "short_goal.yaml"


def _suite(tmp_path, cases, **top) -> object:
    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump({"suite": "t", "mode": "headless", "timeout": 120, **top, "cases": cases}))
    return path


def test_a_suite_expands_fields_grids_and_faults_into_named_cases(tmp_path):
    path = _suite(tmp_path, [
        {"fields": {"seeds": [3, 5], "directions": ["backward"]}},
        {"scenario": str(SHORT), "grid": {"planner.horizon": [20, 30], "planner.safety_margin": [0.2, 0.3]}},
        {"scenario": "fullstack_backward_obstacles", "mode": "fullstack", "faults": ["none", "drop_pose:0.5"]},
    ])
    suite = load_suite(path)
    ids = [c.id for c in suite.cases]
    assert ids[:2] == ["field_03_backward", "field_04_backward"]
    assert "short_goal+planner.horizon=30+planner.safety_margin=0.2" in ids and len(ids) == 2 + 4 + 2
    grid = next(c for c in suite.cases if c.id.endswith("horizon=20+planner.safety_margin=0.3"))
    assert grid.scenario["planner"]["horizon"] == 20 and grid.scenario["planner"]["safety_margin"] == 0.3
    assert grid.scenario["planner"]["solver"] == "rti"               # the rest of the file is kept
    faulty = [c for c in suite.cases if c.mode == "fullstack"]
    assert [c.fault for c in faulty] == [None, "drop_pose:0.5"]
    assert not any(c.record for c in suite.cases)
    # a suite's record: true reaches each full-stack case's tt-bringup as --record, with the real-time pace
    recorded = load_suite(_suite(tmp_path, [{"scenario": "fullstack_backward_obstacles"},
                                            {"scenario": "fullstack_forward_loop", "record": False}],
                                 mode="fullstack", record=True, realtime=True)).cases
    assert [c.record for c in recorded] == [True, False]
    commands = [batch.case_command(c.as_dict(), tmp_path / "s.yaml", tmp_path / "o") for c in recorded]
    assert ["--record" in cmd for cmd in commands] == [True, False] and all("--realtime" in c for c in commands)
    mixed = load_suite(_suite(tmp_path, [{"scenario": "fullstack_backward_obstacles", "mode": "fullstack"},
                                         {"scenario": str(SHORT)}], record=True)).cases
    assert [c.record for c in mixed] == [True, False]       # the suite's default reaches full-stack cases only
    # a waypoint file named relative to its scenario still resolves from the case's own folder
    loop = load_suite(_suite(tmp_path, [{"scenario": "fullstack_forward_loop", "mode": "fullstack"}])).cases[0]
    assert loop.scenario["path"]["file"].startswith("/")


@pytest.mark.parametrize("cases, message", [
    ([{"scenario": str(SHORT), "grid": {"planner.horizon": [20, 100000]}}], "horizon"),
    ([{"scenario": str(SHORT), "set": {"planer.horizon": 20}}], "planer"),
    ([{"fields": {"seeds": [5, 2]}}], "seeds"),
    ([{"scenario": str(SHORT), "faults": ["drop_pose:0.5"]}], "faults need mode: fullstack"),
    ([{"scenario": str(SHORT), "record": True}], "recording needs mode: fullstack"),
    ([{"scenario": "fullstack_backward_obstacles", "mode": "fullstack", "record": "yes"}],
     "cases[0].record: expected true or false"),
    ([{"scenario": "fullstack_backward_obstacles", "mode": "fullstack", "faults": ["explode:1"]}], "explode"),
    ([{"scenario": str(SHORT)}, {"scenario": str(SHORT)}], "appears twice"),
    ([{"scenario": "no_such_scenario"}], "no_such_scenario"),
])
def test_a_bad_suite_is_refused_in_one_line_before_anything_runs(tmp_path, cases, message):
    out = tmp_path / "out"
    res = subprocess.run([str(BIN / "tt-batch"), str(_suite(tmp_path, cases)), "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in res.stderr, res.stderr
    assert not out.exists()


def test_the_pool_records_a_crash_and_a_wall_timeout_and_a_rerun_resumes(tmp_path, monkeypatch):
    path = _suite(tmp_path, [
        {"scenario": str(SHORT), "grid": {"planner.horizon": [20, 30]}},
        {"scenario": str(SCENARIOS / "forward_circle.yaml"), "timeout": 0.5},     # a mission of ~6 s wall
    ])
    suite = load_suite(path)
    crash_id = "short_goal+planner.horizon=30"
    real = batch.case_command

    def crashing(case, scenario_file, out):
        if case["id"] == crash_id:
            return [sys.executable, "-c", "import sys; print('boom', file=sys.stderr); raise SystemExit(-6)"]
        return real(case, scenario_file, out)

    monkeypatch.setattr(batch, "case_command", crashing)
    out = tmp_path / "out"
    assert execute(suite, BatchOptions(out, workers=2)) == 1                 # not every case succeeded
    rows = read_results(out / "results.jsonl")
    assert set(rows) == {c.id for c in suite.cases}
    ok = rows["short_goal+planner.horizon=20"]
    assert ok["outcome"] == "goal" and ok["success"] and ok["metrics"]["steps"] > 0
    assert (out / "cases" / ok["case"] / "run" / "metrics.json").is_file()
    assert rows[crash_id]["outcome"] == "crash" and "boom" in rows[crash_id]["detail"]
    assert rows["forward_circle"]["outcome"] == "wall_timeout" and rows["forward_circle"]["metrics"] is None
    summary = (out / "summary.md").read_text()
    assert "1/3 cases succeed" in summary and "2 crashed or timed out" in summary

    # a re-run skips what is recorded; --retry-failed runs the crash and the timeout again
    lines = (out / "results.jsonl").read_text().splitlines()
    assert execute(suite, BatchOptions(out, workers=2)) == 1
    assert (out / "results.jsonl").read_text().splitlines() == lines
    monkeypatch.setattr(batch, "case_command", real)
    execute(suite, BatchOptions(out, workers=2, retry_failed=True))
    again = read_results(out / "results.jsonl")
    assert again[crash_id]["outcome"] == "goal"
    assert again["short_goal+planner.horizon=20"] == ok
    assert len((out / "results.jsonl").read_text().splitlines()) == len(lines) + 2


def test_a_local_ray_instance_gives_the_pool_s_results(tmp_path):
    pytest.importorskip("ray")
    path = _suite(tmp_path, [{"scenario": str(SHORT), "grid": {"planner.horizon": [20, 30]}}])
    suite = load_suite(path)
    assert execute(suite, BatchOptions(tmp_path / "pool", workers=2)) == 0
    assert execute(suite, BatchOptions(tmp_path / "ray", ray="local")) == 0
    pool, ray = read_results(tmp_path / "pool" / "results.jsonl"), read_results(tmp_path / "ray" / "results.jsonl")
    assert set(pool) == set(ray) and len(ray) == 2
    for case in pool:
        a, b = pool[case]["metrics"], ray[case]["metrics"]
        for key in ("steps", "final_position_error_m", "max_abs_hitch_rad", "min_clearance_m"):
            assert a[key] == b[key], (case, key)
    assert (tmp_path / "ray" / "cases" / "short_goal+planner.horizon=20" / "run" / "metrics.json").is_file()


def test_progress_draws_a_bar_on_a_terminal_and_plain_lines_otherwise():
    tty = io.StringIO()
    p = Progress(4, "suite", stream=tty, tty=True)
    p.update(1)
    p.write("case a: goal")
    p.update(4, "4 succeeded")
    p.close()
    text = tty.getvalue()
    assert "\r" in text and "[######..................]" in text and "case a: goal\n" in text
    assert "4/4 (100 %)" in text and "ETA 0:00" in text
    plain = io.StringIO()
    p = Progress(10, "suite", stream=plain, tty=False, every=3600)
    for i in range(1, 11):
        p.update(i)
    p.close()
    lines = plain.getvalue().splitlines()
    assert "\r" not in plain.getvalue() and len(lines) == 2      # the first update and the end, not one per case
    assert lines[-1].startswith("suite: 10/10 (100 %)")


def test_progress_of_a_resumed_batch_paces_only_the_cases_run_now(monkeypatch):
    import evaluation.progress as progress
    now = [100.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: now[0])
    p = Progress(100, "suite", stream=io.StringIO(), tty=False)
    p.update(60)              # 60 cases were in results.jsonl already
    now[0] += 10.0
    p.update(70)              # 10 cases in 10 s: 30 left take 30 s
    assert p.eta() == 30.0


def test_the_cpu_table_has_a_recorder_column_only_when_a_run_recorded():
    from evaluation.fullstack_table import PROCESSES, cpu_table
    plain = {"scenario": "a", "cpu_s_per_sim_s": {p: 0.1 for p in PROCESSES}}
    recorded = {"scenario": "b", "cpu_s_per_sim_s": {**plain["cpu_s_per_sim_s"], "tt-record": 0.25}}
    assert "tt-record" not in cpu_table([plain])
    head, _, row_a, row_b = cpu_table([plain, recorded]).splitlines()
    assert head.endswith("| tt-record | total |")
    assert row_a.endswith(f"| - | {0.1 * len(PROCESSES):.3f} |")
    assert row_b.endswith(f"| 0.250 | {0.1 * len(PROCESSES) + 0.25:.3f} |")


_STACK_LIKE = """
import signal, subprocess, sys, time
node = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"], start_new_session=True)
open(sys.argv[1], "w").write(str(node.pid))
def stop(*_):
    node.terminate()
    node.wait()
    print("stopped my node")
    sys.exit(0)
signal.signal(signal.SIGTERM, stop)
signal.signal(signal.SIGINT, stop)
time.sleep(120)
"""


@pytest.mark.parametrize("how", ["timeout", "interrupt"])
def test_a_stack_run_as_a_child_is_stopped_not_killed_so_its_nodes_stop_too(tmp_path, how, monkeypatch):
    """tt-bringup starts its nodes in sessions of their own and stops them when signalled; killed
    outright (what subprocess.run does on its timeout or a Ctrl-C) it cannot, and they run on. A
    stand-in with one such node, run by the benches' helper: on the timeout and on an interrupt of
    the caller the node is gone, and the timeout or the interrupt is raised as subprocess.run does."""
    import os
    import sys
    import time
    from evaluation import processes

    pid_file = tmp_path / "node.pid"
    cmd = [sys.executable, "-c", _STACK_LIKE, str(pid_file)]
    if how == "timeout":
        with pytest.raises(subprocess.TimeoutExpired) as timed_out:      # raised as subprocess.run does
            processes.run_stopping_cleanly(cmd, timeout=3.0, grace=10.0)
        assert "stopped my node" in timed_out.value.output
    else:
        communicate = subprocess.Popen.communicate

        def interrupted(self, *args, **kwargs):
            if kwargs.get("timeout") == 30.0:   # the caller's wait, not the helper's own after the stop
                while not pid_file.exists() or not pid_file.read_text():
                    time.sleep(0.05)
                time.sleep(0.5)
                raise KeyboardInterrupt
            return communicate(self, *args, **kwargs)
        monkeypatch.setattr(subprocess.Popen, "communicate", interrupted)
        with pytest.raises(KeyboardInterrupt):
            processes.run_stopping_cleanly(cmd, timeout=30.0, grace=10.0)
    node = int(pid_file.read_text())
    with pytest.raises(ProcessLookupError):
        os.kill(node, 0)
