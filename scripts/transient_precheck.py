"""The curvature-change bound at the planner's stage length and at 2 and 4 times it (what
``nmpc_planner.planner.PRECHECK_COARSEN`` rests on): bound and IPOPT time of each.

    .venv/bin/python scripts/transient_precheck.py

For each scenario, the vehicle is placed on the path's steady state 6 m before the first
curvature change (past the first third of the path for the S-curve and the figure eight, whose
starts are planned separately), with the steady steering, and the transient's first stage (the
min-max bound) is solved over ``transient_horizon`` at each stage length.
"""

from __future__ import annotations

import time

import numpy as np

from evaluation.scenario import load_scenario
from nmpc_planner import transient
from nmpc_planner.path import hitch_and_steer
from tt_common.resources import package_share

SCENARIOS = ("fullstack_forward_loop", "fullstack_backward_loop", "transient_forward_figure8_hitch",
             "transient_backward_scurve_offset")


def main() -> None:
    for name in SCENARIOS:
        sc = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
        path, s, d = sc.path, sc.settings, sc.mission.direction_sign()
        hitch, steer = hitch_and_steer(path, sc.vehicle, d, s.hitch_max)
        base = 0 if name.startswith("fullstack") else len(hitch) // 3
        change = base + int(np.argmax(np.abs(hitch[base:] - hitch[base]) > transient.OFF_STEADY[2]))
        i0 = path.index_at(path.s[change] - 6.0)
        start = np.array([*path.points[i0], path.heading[i0] + (0.0 if d > 0 else np.pi), hitch[i0]])
        for factor in (1, 2, 4):
            limits = transient.Limits(s.dt * factor, s.speed_max, s.steering_max, s.steer_rate_max,
                                      s.hitch_max - s.hitch_margin)
            steps = transient.steps_for(path, limits, i0, s.transient_horizon)
            t0 = time.perf_counter()
            plan = transient.plan(path, sc.vehicle, limits, start, d, steps, steer0=float(steer[i0]),
                                  settle=False, start_index=i0)
            print(f"{name:34s} stage {limits.dt:.1f} s, {steps:4d} stages: bound {100 * plan.error:6.2f} cm "
                  f"in {time.perf_counter() - t0:5.2f} s", flush=True)


if __name__ == "__main__":
    main()
