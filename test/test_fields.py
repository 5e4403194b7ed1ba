"""The seeded random obstacle fields of ``tt-fields`` (issue 7)."""

import math

from evaluation.fields import GOAL_X, field, fields_table, run_one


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


def test_one_reversing_field_succeeds_and_the_table_reports_it():
    row = run_one((7, "backward"))
    assert row["success"] and row["collisions"] == 0 and not row["hitch_violation"], row
    table = fields_table([row])
    assert "| backward | 1 | 1 (100 %) | 0 | 0 |" in table
