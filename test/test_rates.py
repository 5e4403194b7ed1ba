"""The horizon by time or distance, the control period apart from the OCP's grid, steering-only
missions judged where they cross the goal's line."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from evaluation.closed_loop import run_closed_loop
from evaluation.courses import course_case
from evaluation.scenario import load_scenario, parse_scenario
from nmpc_planner.feasibility import horizon_warning
from nmpc_planner.backend import make_solver
from nmpc_planner.ocp import NmpcSettings
from tt_common.errors import ConfigError
from tt_common.vehicle import VehicleParams

SCENARIOS = Path(__file__).resolve().parents[1] / "config" / "scenarios"


def test_the_horizon_by_distance_or_time_gives_the_papers_step_count_for_the_papers_vehicle():
    """dt 0.2 s at 0.2 m/s: 2.4 m of travel or 12 s are the paper's N = 60."""
    assert NmpcSettings().steps == 60
    assert NmpcSettings(horizon_distance=2.4).validate().steps == 60
    assert NmpcSettings(horizon_time=12.0).validate().steps == 60
    assert NmpcSettings(horizon_distance=40.0, speed_max=2.5, dt=0.4).validate().steps == 40
    assert make_solver(NmpcSettings(horizon_distance=1.2, solver="rti"), VehicleParams()).N == 30


@pytest.mark.parametrize("settings, key", [
    (dict(horizon_time=10.0, horizon_distance=5.0), "planner.horizon_time and planner.horizon_distance"),
    (dict(horizon_distance=500.0), "planner.horizon_distance"),
    (dict(horizon_time=-1.0), "planner.horizon_time"),
    (dict(control_period=0.3), "planner.control_period"),
])
def test_a_bad_horizon_or_control_period_is_refused_naming_the_key(settings, key):
    with pytest.raises(ConfigError) as exc:
        NmpcSettings(**settings).validate()
    assert str(exc.value).startswith(key), exc.value


def test_a_horizon_shorter_than_the_vehicle_in_travel_is_warned_naming_both():
    semi = VehicleParams(tractor_wheelbase=5.74, trailer_length=10.19, width=2.5)
    short = NmpcSettings(dt=0.08, horizon=60, speed_max=2.0)
    text = horizon_warning(semi, short)
    assert text is not None and "9.60 m of travel" in text and "vehicle's length 15.93 m" in text, text
    assert horizon_warning(semi, dataclasses.replace(short, dt=0.4, horizon_distance=40.0)) is None


def test_the_warm_start_shifts_by_the_control_period():
    """With a control period of a fifth of dt the next warm start is the plan a fifth of a stage on."""
    sc = load_scenario(SCENARIOS / "forward_circle.yaml")
    s = dataclasses.replace(sc.settings, solver="rti", control_period=0.04)
    solver = make_solver(s, sc.vehicle)
    ref = np.tile(sc.start, (s.steps + 1, 1))
    ref[:, 0] += np.arange(s.steps + 1) * 0.04
    uref = np.tile([0.2, 0.0], (s.steps, 1))
    result = solver.solve(sc.start, np.zeros(2), ref, uref)
    assert result.success
    warm = solver._warm["w"][solver._u_at]
    np.testing.assert_allclose(warm[:-1], 0.8 * result.u[:-1] + 0.2 * result.u[1:], atol=1e-12)


def test_a_25_hz_control_loop_on_the_papers_grid_tracks_the_circle_within_a_centimetre_of_the_equal_grid():
    """forward_circle (dt 0.2 s), rti: steps every 0.04 s with the OCP on its 0.2 s grid track the
    circle as closely as steps every 0.2 s (path RMSE within 1 cm, both reach the goal)."""
    sc = load_scenario(SCENARIOS / "forward_circle.yaml")
    runs = {}
    for period in (0.0, 0.04):
        settings = dataclasses.replace(sc.settings, solver="rti", control_period=period)
        runs[period], log = run_closed_loop(dataclasses.replace(sc, settings=settings))
        assert runs[period]["success"], runs[period]["outcome"]
        assert log.t[0] == pytest.approx(settings.period)
    assert abs(runs[0.04]["path_rmse_m"] - runs[0.0]["path_rmse_m"]) < 0.01, runs
    assert runs[0.04]["steps"] > 4 * runs[0.0]["steps"]


def _paper_course(aside: float = 0.0):
    """A random course reversed at 0.2 m/s; the goal ``aside`` metres beside the course's end."""
    case = course_case(3, "backward", [1.0, 5.0, 10.0], "paper", speed=0.2)
    case["planner"] = {"solver": "rti"}
    yaw = case["goal"]["yaw"]
    case["goal"]["x"] -= aside * math.sin(yaw)
    case["goal"]["y"] += aside * math.cos(yaw)
    return parse_scenario(case, "course")


def test_a_steering_only_mission_is_judged_where_it_crosses_the_goals_line():
    """Reversing at the caller's 0.2 m/s from 1 m / 5 deg / 10 deg off a random course: the trailer
    axle crosses the end's line within the tolerances (the final errors are those at the crossing),
    and its heading stays within 45 deg of the course."""
    metrics, log = run_closed_loop(_paper_course())
    assert metrics["outcome"] == "goal" and metrics["success"], metrics
    assert metrics["final_position_error_m"] <= 0.15 and metrics["final_yaw_error_rad"] <= 0.1
    assert metrics["path_heading_max_error_rad"] < math.radians(45)
    assert np.allclose(np.asarray(log.control)[:, 0], -0.2)      # the caller's speed throughout


def test_a_steering_only_mission_that_crosses_the_goals_line_outside_its_tolerance_ends_saying_so():
    """The goal 0.4 m beside the course's end: the vehicle follows the course, crosses the goal's line
    0.4 m aside, and the mission ends there with the reason, not by running on to max_time."""
    scenario = _paper_course(aside=0.4)
    metrics, _ = run_closed_loop(scenario)
    assert metrics["outcome"] == "missed" and not metrics["success"], metrics
    assert metrics["missed"].startswith("crossed the goal's line 0.4"), metrics["missed"]
    assert "tolerances 0.15 m, 0.1 rad" in metrics["missed"]
    assert metrics["sim_time_s"] < 0.75 * scenario.max_time


def test_the_semi_trailer_preset_reverses_from_off_its_course_without_swinging_out():
    """The road semi-trailer preset (config/vehicles/semi_trailer.yaml: 40 stages of 0.4 s, 12.5 Hz
    control) reversing at 2 m/s steering-only from 2 m / 10 deg / 20 deg off a random course: the end
    pose reached, the trailer's heading never 45 deg off the course."""
    case = course_case(4, "backward", [2.0, 10.0, 20.0], "semi_trailer")
    scenario = parse_scenario(case, "course")
    assert scenario.settings.steps == 40 and scenario.settings.period == pytest.approx(0.08)
    assert scenario.vehicle.trailer_length == 10.19 and scenario.speed == 2.0
    metrics, _ = run_closed_loop(scenario)
    assert metrics["success"], metrics
    assert metrics["path_heading_max_error_rad"] < math.radians(45), metrics["path_heading_max_error_rad"]


def test_the_settings_split_by_concern_each_with_its_own_ranges():
    """NmpcSettings joins four concern classes; every field belongs to exactly one, each concern checks
    only its own fields against its own ranges, and the joined class checks them all plus the rules
    between concerns (a backend that needs multiple shooting)."""
    from nmpc_planner import ocp
    concerns = {c: {f.name for f in dataclasses.fields(c)} for c in ocp.SETTINGS_CONCERNS}
    names = [n for fields in concerns.values() for n in fields]
    assert len(names) == len(set(names)) and set(names) == {f.name for f in dataclasses.fields(NmpcSettings)}
    ranges = {ocp.OcpSettings: ocp.OCP_RANGES, ocp.TrackingSettings: ocp.TRACKING_RANGES,
              ocp.RouteSettings: ocp.ROUTE_RANGES, ocp.BackendSettings: ocp.BACKEND_RANGES}
    for concern, table in ranges.items():
        assert set(table) <= concerns[concern]
        name, (lo, hi) = next(iter(table.items()))
        bad = dataclasses.replace(NmpcSettings(), **{name: type(hi)(hi * 2 + 1)})
        with pytest.raises(ConfigError, match=f"planner.{name}: must be within"):
            concern.validate(bad)
        for other in set(ranges) - {concern}:
            other.validate(bad)        # not this concern's field: not its check
    with pytest.raises(ConfigError, match="planner.solver: fatrop needs shooting: multiple"):
        NmpcSettings(solver="fatrop", shooting="single").validate()
    ocp.BackendSettings.validate(NmpcSettings(solver="fatrop", shooting="single"))   # a rule between concerns
