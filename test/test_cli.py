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
    assert "{ipopt,fatrop,sqp,sqp_rti,rti,acados}" in out and "{multiple,single}" in out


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


def _partial_bound(res) -> float:
    """The bound of a run with --steps short of the path's end: printed as partial, never as the path's."""
    out = json.loads(res.stdout)
    assert "min_max_path_error_m" not in out and out["covers"].startswith("partial: "), out
    assert out["covered_m"] < out["path_length_m"], out
    return out["partial_bound_m"]


def test_bound_of_the_paper_start():
    res = run("bound_main", str(SCENARIOS / "forward_circle_paper_start.yaml"), "--steps", "200")
    assert res.returncode == 0, res.stderr
    assert 0.9 < _partial_bound(res) < 1.1


def test_bound_over_the_whole_path_is_labelled_so():
    """Without --steps the bound's stages run to near the path's end: the path's bound, with what it
    covered (the paper's start, 1 m beside its half circle: the bound is that metre)."""
    res = run("bound_main", str(SCENARIOS / "forward_circle_paper_start.yaml"))
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["covers"].startswith("path to ") and "partial_bound_m" not in out, out
    assert 0.85 * out["path_length_m"] <= out["covered_m"] <= out["path_length_m"], out
    assert 0.9 < out["min_max_path_error_m"] < 1.1, out


def test_bound_of_a_path_beyond_the_hitch_limit_is_the_path_checks_finding(tmp_path):
    """The figure eight needs a steady hitch of 0.68 rad in its lobes: with hitch_max 0.65 (within
    the 10 % margin, so the mission is accepted, tracked at the limit) tt-bound prints the finding,
    not a bound."""
    import yaml
    data = yaml.safe_load((SCENARIOS / "transient_backward_figure8_offset.yaml").read_text())
    data["limits"]["hitch_max"] = 0.65
    data["path"]["file"] = str(SCENARIOS / data["path"]["file"])
    (tmp_path / "f8.yaml").write_text(yaml.safe_dump(data))
    res = run("bound_main", str(tmp_path / "f8.yaml"))
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["min_max_path_error_m"] is None and "partial_bound_m" not in out, out
    (finding,) = out["path_check"]
    assert "the steady turn needs a hitch of" in finding and "planner.hitch_max" in finding, finding


def test_bound_prints_each_curvature_change_the_hitch_cannot_follow_with_its_bound():
    """The shipped S-curve: one change (its switch between the arcs), bounded in centimetres, the
    circle none."""
    res = run("bound_main", str(SCENARIOS / "transient_forward_scurve_heading.yaml"), "--steps", "20")
    assert res.returncode == 0, res.stderr
    (change,) = json.loads(res.stdout)["curvature_changes"]
    assert change["from_m"] < change["to_m"] and change["hitch_rate_ratio"] > 1.0, change
    assert 0.01 < change["bound_m"] < 0.2, change
    res = run("bound_main", str(SCENARIOS / "forward_circle_paper_start.yaml"), "--steps", "20")
    assert json.loads(res.stdout)["curvature_changes"] == []


def test_bound_of_a_waypoint_path_matches_the_same_arc_in_closed_form(tmp_path):
    """tt-bound on any path: the paper-start arc given as waypoints (a polyline of 400 points)
    gives the closed-form arc's bound; an S-curve of waypoints gets a bound too."""
    import math
    import yaml
    data = yaml.safe_load((SCENARIOS / "forward_circle_paper_start.yaml").read_text())
    angles = [-math.pi / 2 + math.pi * i / 399 for i in range(400)]
    data["path"] = {"type": "waypoints", "points": [[5.0 + 5.0 * math.cos(a), 5.0 + 5.0 * math.sin(a)]
                                                    for a in angles]}
    (tmp_path / "wp.yaml").write_text(yaml.safe_dump(data))
    arc = run("bound_main", str(SCENARIOS / "forward_circle_paper_start.yaml"), "--steps", "200")
    wp = run("bound_main", str(tmp_path / "wp.yaml"), "--steps", "200")
    assert arc.returncode == 0 and wp.returncode == 0, wp.stderr
    a, b = (_partial_bound(r) for r in (arc, wp))
    assert abs(a - b) < 0.01, (a, b)
    # an S: a left arc, then a right one; started 0.5 m to the side, the bound is at least that,
    # and more than from a start on the path
    s_points = [[4.0 * math.sin(t), 4.0 - 4.0 * math.cos(t)] for t in [math.pi * i / 100 for i in range(101)]]
    s_points += [[-4.0 * math.sin(t), 12.0 - 4.0 * math.cos(t)] for t in [math.pi * i / 100 for i in range(1, 101)]]
    data.update(path={"type": "waypoints", "points": s_points}, start={"x": 0.0, "y": -0.5, "yaw": 0.0, "hitch": 0.0},
                goal={"x": s_points[-1][0], "y": s_points[-1][1], "yaw": 0.0, "tolerance": 0.1, "yaw_tolerance": 0.1})
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    data["start"]["y"] = 0.0
    (tmp_path / "s_on.yaml").write_text(yaml.safe_dump(data))
    bounds = []
    for name in ("s.yaml", "s_on.yaml"):
        res = run("bound_main", str(tmp_path / name), "--steps", "150")
        assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
        bounds.append(_partial_bound(res))
    assert bounds[0] >= 0.5 - 1e-3 and bounds[1] < bounds[0], bounds
