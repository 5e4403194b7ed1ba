"""No silent waits: a node whose inputs do not come says which topic and why, and stops once it comes."""

from __future__ import annotations

import time

from rosgraph_msgs.msg import Clock

from conftest import ROOT
from rostest import Probe, domain_id, node_args, start, stop
from tt_common.ros.conversions import stamp_of


def _log_lines(path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def test_planner_on_sim_time_names_what_it_waits_for(tmp_path):
    dom = domain_id()
    log = tmp_path / "planner.log"
    # the simulated stack's files: use_sim_time is true, and nothing publishes /clock
    proc = start("nmpc_planner", dom, *node_args("nmpc_planner", ROOT / "test" / "data" / "short_goal.yaml", tmp_path),
                 log=log)
    probe = Probe(dom)
    try:
        end = time.monotonic() + 40.0
        while time.monotonic() < end and not any("no message on /clock" in ln for ln in _log_lines(log)):
            probe.spin_for(0.5)
        first = _log_lines(log)
        clock = probe.node.create_publisher(Clock, "/clock", 10)
        t, seen_from = 0.0, len(first)
        end = time.monotonic() + 12.0               # two more checks of the watch, with /clock running
        while time.monotonic() < end:
            t += 0.05
            clock.publish(Clock(clock=stamp_of(t)))
            probe.spin_for(0.05)
        later = _log_lines(log)[seen_from:]
    finally:
        code = stop(proc)
        probe.close()
    warned = [ln for ln in first if "no message on" in ln]
    assert any("/clock" in ln and "use_sim_time is true" in ln for ln in warned), first
    assert any("/ndt_pose" in ln and "ndt_localizer" in ln for ln in warned), first
    assert any("/joint_states" in ln for ln in warned), first
    assert all("WARN" in ln for ln in warned), warned
    later_warned = [ln for ln in later if "no message on" in ln]
    assert later_warned and not any("/clock" in ln for ln in later_warned), later   # /clock came: no longer said
    assert any("/ndt_pose" in ln for ln in later_warned), later                     # the pose still missing
    assert code == 0
