"""The default scenario of ``make demo`` through the full stack: the mission a user runs first."""

from __future__ import annotations

import json
import subprocess

from conftest import SCENARIOS
from rostest import BIN, domain_id, env_for


def test_the_demo_mission_succeeds_through_the_full_stack(tmp_path):
    out = tmp_path / "demo"
    res = subprocess.run([str(BIN / "tt-bringup"), str(SCENARIOS / "fullstack_backward_obstacles.yaml"), "--out",
                          str(out), "--no-plots", "--wall-timeout", "500", "--domain-id", str(domain_id())],
                         capture_output=True, text=True, timeout=600, env=env_for(0))
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    m = json.loads((out / "metrics.json").read_text())
    assert m["success"] and m["collisions"] == 0 and m["sim_contacts"] == 0, m
    assert m["final_position_error_m"] <= 0.1 and m["min_clearance_m"] >= 0.3
    # every obstacle found by perception as a static one (a track taken for moving would not count)
    assert m["obstacles_detected"] == m["obstacles_total"] == 3
