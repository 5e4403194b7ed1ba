"""Headless closed loop (Algorithm 1, receding horizon) on the finely integrated kinematic plant.

Each step: measure the state (optional seeded noise), hand it to the mission supervisor
(:mod:`nmpc_planner.supervisor`, the planner node's), apply the command it returns for one control
period to the plant. The supervisor decides how the mission ends (goal reached, no route, stalled,
solver failure, refused); the loop adds what only the plant knows: a collision, a hitch beyond the
physical stop, ``max_time``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from nmpc_planner.model import hitch_point, make_plant, tractor_axle, wrap_angle
from nmpc_planner.feasibility import vehicle_clearance
from nmpc_planner.ocp import ControlBackend, hitch_limits
from nmpc_planner.backend import make_solver
from nmpc_planner.path import PathTracker, polyline_distance
from nmpc_planner.mission import direction_name
from nmpc_planner.planner import (MAX_CONSECUTIVE_FAILURES, LocalPlanner, StallDetector,  # noqa: F401
                                  goal_reached, mission_tracker, relevant_obstacles)
from nmpc_planner.route_worker import InlineWorker
from nmpc_planner.supervisor import MissionSupervisor, outcome_kind, outcome_reason
from nmpc_planner.trajopt import RouteRefiner
from evaluation.scenario import Scenario
from tt_common.movers import circles_at, rows_at

PHYSICAL_HITCH_STOP = 1.4  # [rad], the jackknife stop of the URDF


@dataclasses.dataclass
class RunLog:
    """Per-step records of a closed-loop run (arrays of length ``steps``, states ``steps + 1``)."""

    t: list = dataclasses.field(default_factory=list)
    state: list = dataclasses.field(default_factory=list)
    control: list = dataclasses.field(default_factory=list)
    solve_time_s: list = dataclasses.field(default_factory=list)
    solver_ok: list = dataclasses.field(default_factory=list)
    status: list = dataclasses.field(default_factory=list)
    clearance: list = dataclasses.field(default_factory=list)
    predicted: list = dataclasses.field(default_factory=list)
    segment: list = dataclasses.field(default_factory=list)
    """Index of the manoeuvre's segment driven at each step (changes at a cusp)."""
    iterations: list = dataclasses.field(default_factory=list)
    """The solver's iterations at each step (:attr:`nmpc_planner.ocp.SolveResult.iterations`)."""
    route: np.ndarray | None = None
    """The coarse route followed by a point-to-point mission, (K, 2), if any."""

    def arrays(self) -> dict[str, np.ndarray]:
        return {"t": np.array(self.t), "state": np.array(self.state), "control": np.array(self.control).reshape(-1, 2),
                "solve_time_s": np.array(self.solve_time_s), "clearance": np.array(self.clearance)}


def make_tracker(scenario: Scenario) -> PathTracker | None:
    """The tracker a mission starts with (scenario path, coarse route or None)."""
    obstacles = relevant_obstacles(scenario.obstacles, scenario.settings, scenario.vehicle)
    return mission_tracker(scenario.settings, scenario.vehicle, scenario.mission, scenario.start, scenario.path,
                           obstacles)[0]


MOVER_KNOWLEDGE = ("velocity", "position", "blind")
"""What the planner is told of the moving obstacles each step: where each is and its velocity (the
default), only where it is (as if static), or nothing (the baselines of the moving-obstacle table)."""


def run_closed_loop(scenario: Scenario, solver: ControlBackend | None = None,
                    progress: Callable[[int, float, np.ndarray, dict], None] | None = None,
                    max_steps: int | None = None, movers: str = "velocity") -> tuple[dict, RunLog]:
    """Run one mission: the planner node's :class:`MissionSupervisor` with its route jobs in line,
    on the kinematic plant. Returns ``(metrics, log)``; see :func:`compute_metrics` for the keys.
    ``movers``: one of :data:`MOVER_KNOWLEDGE`."""
    if movers not in MOVER_KNOWLEDGE:
        raise ValueError(f"movers: one of {', '.join(MOVER_KNOWLEDGE)}, got {movers!r}")
    s = scenario.settings
    vehicle = scenario.vehicle
    state = scenario.start.astype(float).copy()
    log = RunLog()
    log.state.append(state.copy())
    supervisor = MissionSupervisor(vehicle, s, solver or make_solver(s, vehicle), RouteRefiner(s, vehicle),
                                   InlineWorker(), direction=scenario.direction, cusps=scenario.cusps)
    supervisor.set_obstacles(scenario.obstacles)
    supervisor.set_default(scenario.goal, scenario.path)
    period = s.period                 # a control step: dt, or the shorter control_period
    plant = make_plant(vehicle, period, scenario.plant.substeps)
    rng = np.random.default_rng(scenario.plant.seed)
    noise = np.array([scenario.plant.noise_position, scenario.plant.noise_position,
                      scenario.plant.noise_yaw] + [scenario.plant.noise_hitch] * vehicle.n_trailers)
    steps_limit = int(math.ceil(scenario.max_time / period))
    if max_steps is not None:
        steps_limit = min(steps_limit, max_steps)
    outcome = "timeout"
    steered = None if scenario.speed is None else scenario.direction_sign() * scenario.speed
    knowledge = movers
    movers = scenario.movers if knowledge != "blind" else ()
    for step in range(steps_limit + 1):
        t = step * period
        measured = state + noise * rng.standard_normal(len(noise)) if noise.any() else state
        if movers:      # the planner knows where each moving obstacle is (and how fast it goes)
            rows = rows_at(movers, t)
            if knowledge == "position":
                rows[:, 3:] = 0.0
            supervisor.set_moving(rows)
        tick = supervisor.tick(t, measured, speed=steered)
        planner = supervisor.driven
        if planner is not None and planner.route is not None:
            log.route = planner.route
        if outcome_kind(supervisor.mission):
            outcome = outcome_kind(supervisor.mission)
            break
        if step == steps_limit:
            break
        u, result = np.array(tick.u), tick.out.result
        state = plant(state, u)
        clearance = true_clearance(scenario, state, (step + 1) * period)
        log.t.append((step + 1) * period)
        log.state.append(state.copy())
        log.control.append(u.copy())
        log.solve_time_s.append(result.solve_time_s)
        log.solver_ok.append(result.success)
        log.iterations.append(result.iterations)
        log.status.append(result.status)
        log.clearance.append(clearance)
        log.segment.append(planner.segment)
        if step % 10 == 0:
            log.predicted.append(result.x.copy())
        if progress is not None:
            progress(step, (step + 1) * period, state, {"pos_err": planner.distance_to_goal(state),
                                                       "solve_ms": result.solve_time_s * 1e3, "status": result.status})
        if clearance < 0.0:
            outcome = "collision"
            break
        if np.max(np.abs(state[3:])) > PHYSICAL_HITCH_STOP:
            outcome = "jackknife"
            break
    planner = supervisor.driven
    metrics = compute_metrics(scenario, log, outcome, planner.failures if planner is not None else 0)
    if outcome == "no_route":
        metrics["no_route"] = outcome_reason(supervisor.mission)
        if planner is None:         # refused at the start: said at once, not after max_time
            metrics["no_route_time_s"] = supervisor.no_route_time_s   # the planning that refused it
            return metrics, log
    if outcome == "rejected":
        metrics["rejected"] = outcome_reason(supervisor.mission)
    if planner is None:
        return metrics, log
    if planner.stalled is not None:
        metrics["stalled"] = planner.stalled
    if planner.missed is not None:
        metrics["missed"] = planner.missed
    if planner.crossing is not None:    # steering-only: judged where it crossed the goal's line
        metrics["final_position_error_m"], metrics["final_yaw_error_rad"] = planner.crossing
    metrics.update(maneuver_metrics(planner))
    if planner.maneuver is not None:      # the trailer axle's track, for the reports' figures (<= 300 points)
        states = np.asarray(log.state)
        step = max(1, int(math.ceil(len(states) / 300)))
        metrics["track_xy"] = np.round(np.vstack([states[::step, :2], states[-1:, :2]]), 3).tolist()
    metrics["segment_at_end"] = planner.segment + 1
    metrics["replans"] = planner.replans
    metrics["recoveries"] = planner.recoveries
    metrics["reapproaches"] = planner.reapproaches
    metrics["route_optimizations"] = planner.refiner.attempts
    metrics["route_optimization_failures"] = planner.refiner.failures
    metrics["route_solver_fallbacks"] = planner.refiner.fallbacks
    metrics["route_solve_time_s"] = max(planner.refiner.solve_times, default=None)
    metrics["transients_planned"] = len(planner.transients)
    metrics["transient_solve_time_s"] = max((p.solve_time_s for p in planner.transients), default=None)
    return metrics, log


def maneuver_metrics(planner: LocalPlanner) -> dict:
    """What the manoeuvre to a point-to-point goal was: segments and their directions, the guesses
    the trajectories converged from, the planned travel (of the last manoeuvre planned: a stall plans
    anew from where it is), and the first planning's solves and time."""
    m = planner.maneuver
    if m is None:
        return {"segments": None}
    first = planner.maneuvers[0]
    return {"segments": len(m.segments), "cusps": m.cusps,
            "segment_directions": [direction_name(seg.direction) for seg in m.segments],
            "guesses": [seg.guess for seg in m.segments], "planned_travel_m": m.travel,
            "speed_max": planner.settings.speed_max, "maneuvers": len(planner.maneuvers),
            "maneuver_solves": first.solves, "maneuver_time_s": first.time_s}


def true_clearance(scenario: Scenario, state: np.ndarray, t: float) -> float:
    """Clearance [m] of the vehicle at ``state`` from the static obstacles and from every moving one
    where it truly is at time ``t``."""
    obstacles = scenario.obstacles
    if scenario.movers:
        obstacles = np.vstack([obstacles, circles_at(scenario.movers, t)])
    return vehicle_clearance(scenario.vehicle, state, obstacles)


def _stats_ms(times_s: np.ndarray) -> dict[str, float | None]:
    if len(times_s) == 0:
        return {"median": None, "p95": None, "p99": None, "max": None}
    ms = np.asarray(times_s) * 1e3
    return {"median": float(np.median(ms)), "p95": float(np.percentile(ms, 95)),
            "p99": float(np.percentile(ms, 99)), "max": float(np.max(ms))}


def compute_metrics(scenario: Scenario, log: RunLog, outcome: str, solver_failures: int) -> dict:
    """Mission metrics (the keys of ``metrics.json``)."""
    arr = log.arrays()
    states = arr["state"]
    final = states[-1]
    goal = scenario.goal
    hitch_limit = scenario.settings.hitch_max
    limits = np.array(hitch_limits(scenario.settings, scenario.vehicle))
    hitch_abs = np.abs(states[:, 3:])           # (steps, N): every hitch
    max_hitch = float(np.max(hitch_abs))
    # a mission that starts beyond a hitch limit (jackknife recovery) is judged from the moment
    # every hitch is back within its limit
    over = hitch_abs > limits
    judged = hitch_abs
    if over[0].any():
        inside = np.nonzero(~over.any(axis=1))[0]
        judged = hitch_abs[inside[0]:] if len(inside) else hitch_abs
    max_judged = float(np.max(judged))
    within = bool(np.all(np.max(judged, axis=0) <= limits + 1e-3))
    path_max = path_rmse = heading_max = None
    if scenario.path is not None:
        err = polyline_distance(states[:, :2], scenario.path.points)
        path_max = float(np.max(err))
        path_rmse = float(np.sqrt(np.mean(err ** 2)))
        heading_max = path_heading_error(scenario.path, states, scenario.direction_sign())
    clearance = arr["clearance"]
    min_clear = float(np.min(clearance)) if len(clearance) and np.isfinite(clearance).any() else None
    collisions = int(np.sum(np.diff(np.concatenate([[0], (clearance < 0).astype(int)])) == 1)) if len(clearance) else 0
    reached = outcome == "goal"
    success = reached and collisions == 0 and within
    chain = {}
    if scenario.vehicle.n_trailers > 1:
        chain = {"trailers": scenario.vehicle.n_trailers,
                 "max_abs_hitch_per_trailer_rad": [float(v) for v in np.max(hitch_abs, axis=0)],
                 "hitch_limits_rad": [float(v) for v in limits]}
    return {
        "scenario": scenario.name,
        "direction": scenario.direction,
        "shooting": scenario.settings.shooting,
        "solver": scenario.settings.solver,
        "mode": scenario.settings.mode if scenario.path is not None else "point",
        "success": bool(success),
        "outcome": outcome,
        "reached_goal": bool(reached),
        "final_position_error_m": float(np.hypot(final[0] - goal.x, final[1] - goal.y)),
        "final_yaw_error_rad": float(abs(wrap_angle(final[2] - goal.yaw))),
        "collisions": collisions,
        "min_clearance_m": min_clear,
        "max_abs_hitch_rad": max_hitch,
        "max_abs_hitch_after_start_rad": max_judged,
        "hitch_limit_rad": hitch_limit,
        "path_max_error_m": path_max,
        "path_rmse_m": path_rmse,
        "path_heading_max_error_rad": heading_max,
        "steps": len(log.t),
        "sim_time_s": float(log.t[-1]) if log.t else 0.0,
        "solver_failures": int(solver_failures),
        "solve_time_ms": _stats_ms(arr["solve_time_s"]),
        **chain,
    }


def path_heading_error(path, states: np.ndarray, direction: int) -> float:
    """The largest angle between the trailer's direction of travel and the path's tangent at the
    nearest point (followed along the path, not jumped across where it passes close to itself) [rad]."""
    index, worst = None, 0.0
    offset = 0.0 if direction > 0 else math.pi
    for x in states:
        index = path.nearest(x[:2], index)
        worst = max(worst, abs(float(wrap_angle(x[2] + offset - path.heading[index]))))
    return worst


def tractor_track(vehicle, states: np.ndarray) -> np.ndarray:
    """Tractor rear-axle positions (K, 2) for trailer states (K, 4)."""
    return np.array([tractor_axle(x, vehicle) for x in states])


def hitch_track(vehicle, states: np.ndarray) -> np.ndarray:
    return np.array([hitch_point(x, vehicle) for x in states])
