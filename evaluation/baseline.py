"""Pure-pursuit baseline: Autoware's default path follower applied to the tractor.

The tractor's rear axle S1 chases the point ``lookahead`` metres ahead on the path
(the trailer's reference path), with ``steer = atan(2 L1 sin(alpha) / lookahead)``,
``alpha`` the bearing of that point in the tractor frame. Reversing uses the same law
on the tractor with the speed negated and the bearing taken from the rear, which is
what a single-vehicle follower does to a trailer. It knows nothing of the trailer, so
the table shows what the NMPC buys: off-tracking forward, jackknife in reverse.
"""

from __future__ import annotations

import math

import numpy as np

from evaluation.closed_loop import PHYSICAL_HITCH_STOP, RunLog, compute_metrics, goal_reached, make_tracker
from nmpc_planner.model import make_plant, tractor_axle, wrap_angle
from evaluation.scenario import Scenario


def run_pure_pursuit(scenario: Scenario, lookahead: float = 2.0) -> tuple[dict, RunLog]:
    s = scenario.settings
    veh = scenario.vehicle
    plant = make_plant(veh, s.dt, scenario.plant.substeps)
    tracker = make_tracker(scenario)
    if tracker is None:
        raise ValueError("pure pursuit needs a path")
    path = tracker.path
    direction = scenario.direction_sign()
    state = scenario.start.astype(float).copy()
    log = RunLog()
    log.state.append(state.copy())
    outcome = "timeout"
    hint = None
    for step in range(int(math.ceil(scenario.max_time / s.dt))):
        s1 = tractor_axle(state, veh)
        yaw1 = state[2] + state[3]
        hint = path.nearest(s1, hint)
        target = path.points[path.index_at(path.s[hint] + lookahead)]
        heading = yaw1 if direction > 0 else yaw1 + math.pi
        alpha = float(wrap_angle(math.atan2(target[1] - s1[1], target[0] - s1[0]) - heading))
        steer = math.atan(2.0 * veh.tractor_wheelbase * math.sin(alpha) / lookahead) * direction
        steer = float(np.clip(steer, -s.steering_max, s.steering_max))
        u = np.array([direction * s.speed_max, steer])
        state = plant(state, u)
        tracker.progress(state)
        log.t.append((step + 1) * s.dt)
        log.state.append(state.copy())
        log.control.append(u)
        log.solve_time_s.append(0.0)
        log.solver_ok.append(True)
        log.status.append("pure_pursuit")
        log.clearance.append(math.inf)
        if abs(state[3]) > PHYSICAL_HITCH_STOP:
            outcome = "jackknife"
            break
        _, _, reached = goal_reached(scenario.goal, state, tracker)
        if reached:
            outcome = "goal"
            break
        if tracker.remaining() <= 0.01 and path.nearest(tractor_axle(state, veh)) >= len(path.s) - 1:
            outcome = "path_end"
            break
    metrics = compute_metrics(scenario, log, outcome, 0)
    metrics["solve_time_ms"] = {"median": None, "p95": None, "p99": None, "max": None}
    return metrics, log
