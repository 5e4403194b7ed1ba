"""tt-headless / tt-bound as a user runs them: exit codes, outputs, one-line errors."""

import json
import subprocess
import sys

import pytest

from conftest import ROOT, SCENARIOS

METRIC_KEYS = {"scenario", "success", "reached_goal", "final_position_error_m", "final_yaw_error_rad", "collisions",
               "min_clearance_m", "max_abs_hitch_rad", "hitch_limit_rad", "path_max_error_m", "path_rmse_m", "steps",
               "sim_time_s", "solver_failures", "solve_time_ms"}


def run(*args, timeout=300):
    return subprocess.run([sys.executable, "-c", "import sys; from evaluation.cli import %s as m; sys.exit(m())" % args[0],
                           *args[1:]], cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def test_help_lists_choices():
    out = run("headless_main", "--help").stdout
    assert "{ipopt,fatrop,sqp,sqp_rti,rti}" in out and "{multiple,single}" in out


def test_backward_circle_run_writes_metrics_and_plots(tmp_path):
    out = tmp_path / "run"
    res = run("headless_main", str(SCENARIOS / "backward_circle.yaml"), "--out", str(out), "--quiet")
    assert res.returncode == 0, res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics)
    assert metrics["success"] and metrics["path_max_error_m"] <= 0.05
    assert set(metrics["solve_time_ms"]) == {"median", "p95", "p99", "max"}
    for name in ("xy.png", "controls.png", "hitch.png", "error.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporary folder left behind


@pytest.mark.parametrize("content, needle", [
    ("name: x\nstart: {x: 0, y: 0, yaw: 0}\nmax_time: 1\ngoal: {x: 1, y: 0, yaw: 0}\nlimits: {sped_max: 1}\n",
     "did you mean 'speed_max'"),
    ("name: [oops\n", "malformed YAML"),
    ("name: x\nstart: {x: 0, y: 0, yaw: 0}\nmax_time: 1\ngoal: {x: 1, y: 0, yaw: 0}\nplanner: {horizon: 1}\n",
     "planner.horizon"),
])
def test_bad_input_exits_2_with_one_line_and_no_output(tmp_path, content, needle):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(content)
    out = tmp_path / "out"
    res = run("headless_main", str(scenario), "--out", str(out))
    assert res.returncode == 2
    assert needle in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_missing_file_and_bad_choice_exit_2(tmp_path):
    res = run("headless_main", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "no such file" in res.stderr
    res = run("headless_main", str(SCENARIOS / "forward_circle.yaml"), "--out", str(tmp_path / "o"), "--solver", "x")
    assert res.returncode == 2 and "Traceback" not in res.stderr


def test_failed_mission_exits_1(tmp_path):
    scenario = tmp_path / "short.yaml"
    text = (SCENARIOS / "forward_circle.yaml").read_text().replace("max_time: 150.0", "max_time: 2.0")
    scenario.write_text(text)
    res = run("headless_main", str(scenario), "--out", str(tmp_path / "o"), "--quiet")
    assert res.returncode == 1
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["outcome"] == "timeout"


def test_bound_of_the_paper_start():
    res = run("bound_main", str(SCENARIOS / "forward_circle_paper_start.yaml"), "--steps", "200")
    assert res.returncode == 0, res.stderr
    bound = json.loads(res.stdout)["min_max_path_error_m"]
    assert 0.9 < bound < 1.1
