"""The mission supervisor alone, on a fake clock and a fake control backend: every outcome it decides
(goal reached, refused, no_route, stalled, failed: solver, canceled, a goal replaced mid-mission) and
the texts the node, the actions and metrics.json read."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nmpc_planner import supervisor as sup_module
from nmpc_planner.mission import Goal
from nmpc_planner.model import make_plant
from nmpc_planner.ocp import ControlBackend, NmpcSettings, SolveResult
from nmpc_planner.route import NoRouteError
from nmpc_planner.route_worker import InlineWorker, RouteThread
from nmpc_planner.supervisor import MissionSupervisor, outcome_kind, outcome_reason
from nmpc_planner.trajopt import RouteRefiner
from tt_common.vehicle import VehicleParams

VEHICLE = VehicleParams.load()
SETTINGS = NmpcSettings(global_route=False, horizon=10, stall_time=2.0).validate()
"""The paper's goal-only reference (no route optimisation): the supervisor's logic, not the routes."""


class FakeBackend(ControlBackend):
    """Drives straight at the reference's last point (``mode`` "drive"), stands still ("stand") or fails
    every solve ("fail")."""

    name = "fake"

    def __init__(self, mode: str = "drive"):
        super().__init__(SETTINGS, VEHICLE)
        self.mode = mode

    @property
    def speed_allowed(self) -> float:
        return self.settings.speed_max

    def reset(self) -> None:
        pass

    def solve(self, x0, u_prev, ref, uref, obstacles=np.zeros((0, 3)), fixed_speed=None, no_retreat=0):
        N = self.N
        if self.mode == "fail":
            return SolveResult(False, "fake_failure", np.zeros((N, 2)), np.tile(x0, (N + 1, 1)), 1e-4, 1, 0.0, 0.0)
        ahead = float(np.dot(ref[-1, :2] - x0[:2], [math.cos(x0[2]), math.sin(x0[2])]))
        v = 0.0 if self.mode == "stand" else float(np.clip(ahead, -0.5, 0.5))
        u = np.tile([v, 0.0], (N, 1))
        return SolveResult(True, "fake", u, np.tile(x0, (N + 1, 1)), 1e-4, 1, 0.0, 0.0)


def supervisor(mode: str = "drive", worker=None, **kwargs) -> tuple[MissionSupervisor, list[str], list[str]]:
    texts, ends = [], []
    sup = MissionSupervisor(VEHICLE, SETTINGS, FakeBackend(mode), RouteRefiner(SETTINGS, VEHICLE),
                            worker or InlineWorker(), on_mission=texts.append, on_end=ends.append, **kwargs)
    return sup, texts, ends


def drive(sup: MissionSupervisor, state: np.ndarray, ticks: int, t0: float = 0.0) -> tuple[np.ndarray, float]:
    """Run ``ticks`` control ticks on the kinematic plant (or until the mission ends)."""
    plant = make_plant(VEHICLE, SETTINGS.period)
    t = t0
    for _ in range(ticks):
        tick = sup.tick(t, state)
        if outcome_kind(sup.mission):
            break
        if tick.u is not None:
            state = plant(state, np.array(tick.u))
        t += SETTINGS.period
    return state, t


START = np.array([0.0, 0.0, 0.0, 0.0])


def test_a_goal_ahead_is_reached_and_the_vehicle_held_still():
    sup, texts, ends = supervisor()
    sup.request_goal(Goal(3.0, 0.0, 0.0))
    state, _ = drive(sup, START, 200)
    assert sup.mission == "goal_reached" and ends == ["goal_reached"] and texts[0] == "running"
    assert outcome_kind(sup.mission) == "goal" and abs(state[0] - 3.0) <= 0.1
    assert sup.tick(100.0, state).u == (0.0, 0.0)       # held at the goal


def test_nothing_is_commanded_before_a_goal_and_a_refused_goal_holds_the_vehicle():
    sup, texts, ends = supervisor()
    first = sup.tick(0.0, START)
    assert first.u is None and first.mode == "wait" and not texts
    sup.set_obstacles(np.array([[14.0, 0.0, 1.0]]))
    sup.request_goal(Goal(14.0, 0.0, 0.0))              # inside an obstacle
    tick = sup.tick(0.2, START)
    assert sup.mission.startswith("rejected: ") and outcome_kind(sup.mission) == "rejected"
    assert "goal" in outcome_reason(sup.mission) and ends == [sup.mission] and tick.u == (0.0, 0.0)
    assert sup.tick(0.4, START).u == (0.0, 0.0) and sup.rejected["goal"] == 1


def test_a_goal_no_route_reaches_is_refused_before_the_vehicle_moves(monkeypatch):
    def no_route(*args, **kwargs):
        raise NoRouteError("the search explored every reachable state")
    monkeypatch.setattr(sup_module, "LocalPlanner", no_route)
    sup, _, ends = supervisor()
    sup.request_goal(Goal(3.0, 0.0, 0.0))
    tick = sup.tick(0.0, START)
    assert sup.mission == "failed: no_route: the search explored every reachable state"
    assert outcome_kind(sup.mission) == "no_route" and tick.u == (0.0, 0.0) and ends == [sup.mission]


def test_a_vehicle_that_makes_no_progress_ends_stalled():
    sup, _, ends = supervisor("stand")
    sup.request_goal(Goal(3.0, 0.0, 0.0))
    state, t = drive(sup, START, 400)
    assert outcome_kind(sup.mission) == "stalled" and "no progress" in sup.mission, sup.mission
    assert t <= 3 * SETTINGS.stall_time and np.allclose(state, START)


def test_failing_solves_end_the_mission_failed_solver_with_a_stop():
    sup, _, ends = supervisor("fail")
    sup.request_goal(Goal(3.0, 0.0, 0.0))
    ticks = [sup.tick(0.2 * k, START) for k in range(10)]
    assert sup.mission == "failed: solver" and outcome_kind(sup.mission) == "solver_failure"
    assert ends == ["failed: solver"] and ticks[-1].u == (0.0, 0.0)


def test_a_cancel_ends_the_mission_canceled_and_a_new_goal_starts_afresh():
    sup, _, ends = supervisor()
    sup.request_goal(Goal(3.0, 0.0, 0.0))
    state, t = drive(sup, START, 3)
    sup.cancel()
    assert sup.tick(t, state).u == (0.0, 0.0) and sup.mission == "canceled" and ends == ["canceled"]
    assert not sup.busy()
    sup.request_goal(Goal(3.0, 0.0, 0.0))
    drive(sup, state, 200, t)
    assert sup.mission == "goal_reached"


def test_a_goal_asked_for_mid_mission_replaces_the_one_driven():
    sup, _, ends = supervisor()
    sup.request_goal(Goal(3.0, 0.0, 0.0))
    state, t = drive(sup, START, 3)
    sup.request_goal(Goal(2.0, 0.0, 0.0))
    state, _ = drive(sup, state, 200, t)
    assert sup.mission == "goal_reached" and ends == ["goal_reached"] and abs(state[0] - 2.0) <= 0.1
    assert sup.driven.final.goal == Goal(2.0, 0.0, 0.0)


def test_a_threaded_worker_gives_the_same_outcome_as_the_in_line_one():
    pool = RouteThread()
    try:
        sup, _, _ = supervisor(worker=pool)
        sup.request_goal(Goal(3.0, 0.0, 0.0))
        state, _ = drive(sup, START, 400)        # the first route comes from the thread some ticks later
        assert sup.mission == "goal_reached" and abs(state[0] - 3.0) <= 0.1
    finally:
        pool.shutdown()


@pytest.mark.parametrize("text, kind, reason", [
    ("goal_reached", "goal", ""), ("failed: no_route: blocked", "no_route", "blocked"),
    ("failed: stalled: no progress", "stalled", "no progress"), ("failed: solver", "solver_failure", ""),
    ("rejected: goal outside", "rejected", "goal outside"), ("canceled", "canceled", ""),
    ("stopped: deactivated", "stopped", "deactivated"), ("running: segment 1/2 forward", "", ""),
    ("waiting", "", "")])
def test_one_outcome_vocabulary(text, kind, reason):
    assert outcome_kind(text) == kind and outcome_reason(text) == reason


def test_stale_state_stops_with_the_wheels_held_and_says_so():
    sup, _, _ = supervisor()
    sup.request_goal(Goal(3.0, 0.0, 0.0))
    state, t = drive(sup, START, 3)
    tick = sup.tick(t, None, "pose stale (0.80 s)")
    assert tick.u == (0.0, 0.0) and tick.hold_steering and sup.mission == "stopped: pose stale"
    drive(sup, state, 200, t + 0.2)
    assert sup.mission == "goal_reached"



def test_a_second_goal_after_one_reached_is_driven_and_reached_in_its_turn():
    sup, texts, ends = supervisor()
    sup.request_goal(Goal(3.0, 0.0, 0.0))
    state, t = drive(sup, START, 200)
    sup.request_goal(Goal(1.0, 0.0, 0.0))         # behind: reversing (direction auto)
    state, _ = drive(sup, state, 300, t)
    assert ends == ["goal_reached", "goal_reached"] and abs(state[0] - 1.0) <= 0.1, (ends, state)
    assert texts.count("running") == 2


def test_the_goal_is_reached_only_once_the_vehicle_has_stopped_there():
    """Inside the tolerance while still driving is not yet the goal: the vehicle stops there first."""
    from nmpc_planner.planner import GOAL_SPEED
    sup, _, _ = supervisor()
    goal = Goal(3.0, 0.0, 0.0)
    sup.request_goal(goal)
    plant = make_plant(VEHICLE, SETTINGS.period)
    state, t, inside_moving, last = START, 0.0, 0, None
    for _ in range(200):
        tick = sup.tick(t, state)
        if sup.mission == "goal_reached":
            break
        if abs(state[0] - goal.x) <= goal.tolerance and abs(last[0]) >= GOAL_SPEED:
            inside_moving += 1
        state, last, t = plant(state, np.array(tick.u)), tick.u, t + SETTINGS.period
    assert sup.mission == "goal_reached" and abs(last[0]) < GOAL_SPEED, last
    assert inside_moving >= 1          # the tolerance was entered at speed, and the goal not yet reached


def test_a_jackknife_recovery_that_cannot_pull_the_trailer_straight_ends_stalled_with_the_reason():
    """Reversing from beyond the hitch limit starts a recovery (pull forward, hitch straight); one that
    gets nowhere (here the backend never moves) ends the mission instead of recovering until max_time."""
    sup, _, ends = supervisor("stand", direction="backward")
    sup.request_goal(Goal(-8.0, 0.0, 0.0))
    start = np.array([0.0, 0.0, 0.0, 0.9])              # folded beyond hitch_max (0.7)
    state, t = drive(sup, start, 400)
    assert outcome_kind(sup.mission) == "stalled", sup.mission
    assert "jackknife recovery made no progress" in sup.mission and "0.90 rad" in sup.mission
    assert sup.driven.recoveries == 1 and t <= 2 * SETTINGS.stall_time
