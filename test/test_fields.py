"""The seeded random obstacle fields of ``tt-fields`` (issue 7)."""

import math

from conftest import ROOT
from evaluation import fields
from evaluation.batch import load_suite, parse_suite, run_case, summary_fields
from evaluation.fields import GOAL_X, field


def test_fields_are_seeded_and_block_the_straight_line():
    for seed in range(20):
        a, b = field(seed, "forward"), field(seed, "forward")
        assert a == b
        obs = a["obstacles"]
        assert 4 <= len(obs) <= 6
        first = obs[0]
        assert abs(first["y"]) <= 0.5 < first["radius"]             # sits on the straight line
        for i, o in enumerate(obs):
            assert 8.0 <= o["x"] - o["radius"] and o["x"] + o["radius"] <= 24.0
            for p in obs[i + 1:]:
                assert math.hypot(o["x"] - p["x"], o["y"] - p["y"]) - o["radius"] - p["radius"] >= 4.5
        assert field(seed, "backward")["obstacles"] == obs and a["goal"]["x"] == GOAL_X


def test_one_reversing_field_succeeds_in_its_own_process_and_the_table_reports_it(tmp_path):
    case = next(c for c in parse_suite(fields.suite(8), "t", ROOT).cases if c.id == "field_07_backward")
    row = run_case(case.as_dict(), str(tmp_path))
    assert row["outcome"] == "goal" and row["exit_code"] == 0, row
    table, head, ok = summary_fields([row], None)
    assert ok and head.startswith("1/1 seeded random obstacle fields succeed (backward 100 %), 0 collisions")
    assert "| backward | 1 | 1 (100 %) | 0 | 0 |" in table
    crashed = {**row, "outcome": "crash", "metrics": None, "success": False}
    table, head, ok = summary_fields([row, crashed], None)
    assert not ok and "| backward | 2 | 1 (50 %) |" in table
    # 199 of 200 is 99.5 %, never rounded up to 100 %; a field refused before moving is counted apart
    # and its distance to the goal is no final error
    refused = {**row, "outcome": "no_route", "success": False,
               "metrics": {**row["metrics"], "success": False, "outcome": "no_route", "final_position_error_m": 32.0}}
    table, head, ok = summary_fields([row] * 199 + [refused], None)
    assert "(backward 99.5 %)" in head and "| backward | 200 | 199 (99.5 %) | 0 | 0 | 1 |" in table
    assert "/ 3200.0 |" not in table


def test_tt_fields_and_make_fields_run_the_same_suite():
    shorthand = parse_suite(fields.suite(200), "tt-fields", ROOT)
    suite = load_suite(ROOT / "config" / "suites" / "fields.yaml")
    assert [c.id for c in shorthand.cases] == [c.id for c in suite.cases] and len(suite.cases) == 400
    assert [c.scenario for c in shorthand.cases] == [c.scenario for c in suite.cases]


def test_a_field_for_another_vehicle_is_the_same_field_scaled_and_takes_the_preset():
    """config/suites/fields_two_trailers.yaml: the same seeded obstacles, 2.5 times as large, the preset's
    vehicle and tuning under the case's set; the paper's fields unchanged."""
    from evaluation.scenario import parse_scenario
    suite = load_suite(ROOT / "config" / "suites" / "fields_two_trailers.yaml")
    assert len(suite.cases) == 200
    case = next(c for c in suite.cases if c.id == "field_07_backward")
    plain, scaled = field(7, "backward"), case.scenario
    assert [(o["x"], o["radius"]) for o in scaled["obstacles"]] == \
        [(round(o["x"] * 2.5, 2), round(o["radius"] * 2.5, 2)) for o in plain["obstacles"]]
    assert scaled["goal"]["x"] == 2.5 * GOAL_X and scaled["vehicle_params"] == "two_trailers"
    sc = parse_scenario(scaled, base_dir=ROOT)
    assert sc.vehicle.n_trailers == 2 and sc.settings.solver == "rti" and sc.settings.route_optimize
    assert sc.settings.horizon_distance == 20.0 and sc.start.shape == (5,)
