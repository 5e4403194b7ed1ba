"""The manoeuvre search (nmpc_planner.lattice): routes with as many cusps as the space needs, every
hitch within its bound and every body clear all along, and refusals with their reason."""

import math

import numpy as np
import pytest

from evaluation.scenario import parse_scenario
from nmpc_planner import lattice
from nmpc_planner.model import make_plant
from nmpc_planner.ocp import body_circle_centres
from nmpc_planner.route import NoRouteError


def scenario(goal, direction="auto", box=(-15.0, 15.0, -6.0, 6.0), obstacles=(), vehicle_params=None, **planner):
    data = {"name": "search", "direction": direction,
            "limits": {"speed_max": 1.0, "steering_max": 0.5, "hitch_max": 0.7,
                       "x_range": list(box[:2]), "y_range": list(box[2:])},
            "planner": {"solver": "rti", **planner}, "start": {"x": 0.0, "y": 0.0, "yaw": 0.0, "hitch": 0.0},
            "goal": {"x": goal[0], "y": goal[1], "yaw": goal[2]},
            "obstacles": [{"x": x, "y": y, "radius": r} for x, y, r in obstacles], "max_time": 300.0}
    if vehicle_params:
        data["vehicle_params"] = vehicle_params
        data["start"].pop("hitch")
    return parse_scenario(data)


def _search(sc, directions=(1, -1)):
    sc.settings.search_time = 60.0     # a busy machine: the budget is not what these tests check
    return lattice.search(sc.vehicle, sc.settings, sc.start, sc.goal.state[:3], directions, sc.obstacles)


def _check_route(sc, result):
    """Every state of every segment: within the hitch bounds, the trailer axle in the box, every covering
    circle clear of every obstacle; segments continuous and alternating in direction; the end near the goal."""
    table = lattice.primitive_table(sc.vehicle, sc.settings, lattice.SearchGrid.from_settings(sc.settings))
    (x0, x1), (y0, y1) = sc.settings.x_range, sc.settings.y_range
    for a, b in zip(result.segments, result.segments[1:]):
        assert a.direction == -b.direction
        assert np.allclose(a.states[-1, :4], b.states[0, :4])   # pose and first hitch: exact
        # the hitches behind it snap to their nearest bin at each primitive's end
        assert np.all(np.abs(a.states[-1, 4:] - b.states[0, 4:]) <= 0.5 * sc.settings.search_hitch_step + 1e-9)
    for seg in result.segments:
        s = seg.states
        assert np.all(np.abs(s[:, 3:]) <= table.bounds + 0.5 * sc.settings.search_hitch_step + 1e-6)
        assert np.all(np.abs(s[:, 3]) <= table.bounds[0] + 1e-6)
        assert np.all((s[:, 0] >= x0 - 1e-9) & (s[:, 0] <= x1 + 1e-9) & (s[:, 1] >= y0 - 1e-9) & (s[:, 1] <= y1 + 1e-9))
        assert np.all(np.abs(seg.steer) <= 0.9 * sc.settings.steering_max + 1e-9)
        for cx, cy, r in body_circle_centres(s.T, sc.vehicle, table.circles, lib=np):
            for ox, oy, orad in sc.obstacles:
                assert np.all(np.hypot(cx - ox, cy - oy) >= orad + r - 1e-9)
    end = result.segments[-1].states[-1]
    assert math.hypot(*(end[:2] - sc.goal.state[:2])) <= sc.settings.search_resolution + 1e-9
    assert abs(math.remainder(end[2] - sc.goal.yaw, 2 * math.pi)) <= 0.14


def test_a_primitive_follows_the_model_and_lands_the_hitch_on_its_bin():
    sc = scenario((10.0, 0.0, 0.0))
    table = lattice.primitive_table(sc.vehicle, sc.settings, lattice.SearchGrid.from_settings(sc.settings))
    prims = table.of_code(table.code([2]))
    ds = lattice.SAMPLE_SPACING
    plant = make_plant(sc.vehicle, ds, substeps=20)
    linear = np.isin(prims.rate, [-1, 0, 1]) & (np.abs(prims.steer[:, 0] - prims.steer[:, -1]) > 0)
    for j in np.flatnonzero(linear)[:4]:
        x = prims.samples[j, 0].copy()
        for k, steer in enumerate(prims.steer[j]):      # the same steering on the true plant
            x = plant(x, np.array([prims.direction[j] * 1.0, steer]))
        assert np.allclose(x[:3], prims.samples[j, -1, :3], atol=0.02)
        assert abs(x[3] - prims.end_hitch[j, 0]) < 0.02          # within the plant's zero-order hold


def test_a_three_point_turn_in_a_lane_has_two_or_more_cusps():
    sc = scenario((0.0, 0.0, math.pi))
    result = _search(sc)
    assert result.cusps >= 2
    _check_route(sc, result)


def test_a_parallel_shift_in_a_strip():
    sc = scenario((0.0, 4.0, 0.0), box=(-15.0, 15.0, -3.0, 7.0))
    result = _search(sc)
    assert result.cusps >= 1
    _check_route(sc, result)


def test_a_bay_between_posts_is_reached_in_reverse_with_the_body_clear():
    sc = scenario((10.0, 8.0, -math.pi / 2), box=(0.0, 20.0, -4.0, 11.0), obstacles=((7.5, 8.0, 0.5), (12.5, 8.0, 0.5)))
    result = _search(sc)
    assert result.segments[-1].direction == -1
    _check_route(sc, result)


def test_the_two_trailer_preset_gets_a_route_to_a_goal_turned_beside_it():
    sc = scenario((25.0, 12.0, math.pi / 2), box=(-40.0, 40.0, -40.0, 40.0),
                  vehicle_params="config/vehicles/two_trailers.yaml")
    assert sc.vehicle.n_trailers == 2
    result = _search(sc)
    _check_route(sc, result)


def test_an_unreachable_heading_is_refused_when_every_state_is_explored():
    sc = scenario((4.0, 0.0, math.pi / 2), "forward", (-5.0, 12.0, -6.0, 6.0))
    with pytest.raises(NoRouteError, match=r"no manoeuvre exists .* forward inside the position box .* every state "
                                           r"reachable at the search's resolution .* was explored"):
        _search(sc, (1,))


def test_the_search_stops_at_its_budget_with_the_reason():
    sc = scenario((10.0, 8.0, -math.pi / 2), "forward", (-3.0, 40.0, -14.0, 12.0), search_time=0.3)
    with pytest.raises(NoRouteError, match=r"within the search budget of 0.3 s .*planner.search_time"):
        lattice.search(sc.vehicle, sc.settings, sc.start, sc.goal.state[:3], (1,), sc.obstacles)


def test_a_goal_the_body_cannot_stand_on_is_refused_at_once_naming_the_obstacle():
    # the goal's axle is clear, but at every hitch a covering circle comes within the margin of the post
    sc = scenario((10.0, 0.0, 0.0), box=(-15.0, 30.0, -6.0, 6.0), obstacles=((13.0, 1.3, 0.3),))
    result = lattice.goal_blocked(sc.vehicle, sc.settings, lattice.primitive_table(
        sc.vehicle, sc.settings, lattice.SearchGrid.from_settings(sc.settings)), sc.goal.state[:3], sc.obstacles)
    assert result and "(13.00, 1.30)" in result
    with pytest.raises(NoRouteError, match=r"covering circles come within the safety margin"):
        _search(sc)


def test_the_tight_suite_has_the_cases_the_issue_asks_for_with_their_geometry():
    """200 paper-vehicle and 60 two-trailer goals; each bay leaves 0.5-1 m between the body and each post,
    each lane is 1.2-2 turning diameters wide and asks for a turn of 90-180 deg."""
    from evaluation.batch import load_suite
    from evaluation.tight import HITCH_MAX, _geometry
    from tt_common.vehicle import VehicleParams
    suite = load_suite("config/suites/tight.yaml")
    per_vehicle = {}
    for c in suite.cases:
        per_vehicle.setdefault(c.labels["vehicle"], []).append(c)
    assert len(per_vehicle["paper"]) >= 200 and len(per_vehicle["two_trailers"]) >= 60
    D, W = _geometry(VehicleParams.load(), HITCH_MAX)
    for c in per_vehicle["paper"]:
        data, kind = c.scenario, c.labels["kind"]
        goal = data["goal"]
        if kind == "bay":
            for post in data["obstacles"]:
                spare = abs(post["x"] - goal["x"]) - post["radius"] - 0.5 * W
                assert 0.5 - 0.02 <= spare <= 1.0 + 0.02, (c.id, spare)
        elif kind == "lane":
            y0, y1 = data["limits"]["y_range"]
            assert 1.2 * D - 0.02 <= y1 - y0 <= 2.0 * D + 0.02
            assert math.radians(90) - 1e-3 <= abs(goal["yaw"]) <= math.pi + 1e-3


def test_a_generated_lane_turn_is_reached_headless():
    from evaluation.closed_loop import run_closed_loop
    from evaluation.tight import tight_case
    sc = parse_scenario(tight_case(1, "lane"))
    m, _ = run_closed_loop(sc)
    assert m["success"] and m["cusps"] >= 1 and m["collisions"] == 0, m


def test_a_refused_goal_reports_how_long_the_refusal_took():
    from evaluation.closed_loop import run_closed_loop
    sc = scenario((4.0, 0.0, math.pi / 2), "forward", (-5.0, 12.0, -6.0, 6.0))
    m, _ = run_closed_loop(sc)
    assert m["outcome"] == "no_route" and isinstance(m["no_route_time_s"], float) and m["no_route_time_s"] > 0
