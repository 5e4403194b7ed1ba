"""Whole-mission trajectory optimisation: a kinematically feasible route to the goal pose.

The coarse route of :mod:`nmpc_planner.route` is a polyline with rounded corners: it
avoids the obstacles, but the trailer cannot follow it exactly (its curvature jumps,
the hitch needs distance to build up and to straighten) and it says nothing about the
yaw at the goal. An NMPC with a 2.4 m horizon tracking such a route arrives beside the
goal, or on the wrong heading, and stalls (the failure of the paper's obstacle missions
before this module).

This module solves, once per route, one optimal control problem over the whole mission
in the *travel* domain rather than in time: the tractor moves at unit speed in the
mission's direction, the total travel ``T`` [m] is a variable and each of the ``M``
stages covers ``T / M`` metres::

    min   T + w_d sum (d_{k+1} - d_k)^2 M / T + w_s sum s_k
    s.t.  X_0 = start,  X_{k+1} = RK4(f(., (dir, d_k)), T / M)
          pos(X_M) = goal, yaw(X_M) = goal yaw                 (the parking pose)
          |hitch_k| <= hitch_fraction * hitch_max,  |d_k| <= steering bound
          |d_{k+1} - d_k| <= steering rate per metre * T / M
          trailer axle inside the position box
          body circles clear of every obstacle by the route margin - s_k,  s_k >= 0

It is warm-started from the coarse route (positions, tangent yaw, steady hitch). The
result is the trailer axle path with the hitch and steering along it, which the
tracker uses as reference and feed-forward; when IPOPT does not converge, the caller
keeps the coarse route.
"""

from __future__ import annotations

import dataclasses
import math
import time

import casadi as ca
import numpy as np

from nmpc_planner.model import NX, rates_casadi, steady_hitch, steady_steer
from nmpc_planner.ocp import body_circle_centres, circle_list
from nmpc_planner.path import unwrap_to
from nmpc_planner.vehicle import VehicleParams

STAGE_LENGTH = 0.4
"""Target travel per stage [m]."""
MIN_STAGES = 30
MAX_STAGES = 240


@dataclasses.dataclass
class MissionTrajectory:
    """A feasible mission: ``states`` (M+1, 4) and ``steer`` (M,) [rad] along the route."""

    states: np.ndarray
    steer: np.ndarray
    travel: float
    """Tractor travel over the mission [m]."""
    solve_time_s: float
    iterations: int
    max_slack: float
    """Largest obstacle-margin violation the solution needed [m] (0 when the margin holds)."""


def _resample(points: np.ndarray, n: int) -> np.ndarray:
    pts = np.asarray(points, float)[:, :2]
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-9])
    pts = pts[keep]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, pts[:, 0]), np.interp(t, s, pts[:, 1])])


def initial_guess(route: np.ndarray, direction: int, start: np.ndarray, goal: np.ndarray, stages: int,
                  vehicle: VehicleParams, hitch_bound: float, steer_bound: float) -> tuple[np.ndarray, np.ndarray]:
    """States (M+1, 4) and steering (M,) from the coarse route: tangent yaw, steady hitch."""
    pts = _resample(route, stages + 1)
    d = np.gradient(pts, axis=0)
    travel_heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    ds = np.maximum(np.hypot(*d.T), 1e-9)
    curvature = np.gradient(travel_heading) / ds
    yaw = travel_heading + (0.0 if direction > 0 else math.pi)
    yaw = np.unwrap(np.concatenate([[start[2]], yaw[1:]]))
    hitch = np.clip([steady_hitch(direction * k, vehicle) for k in curvature], -hitch_bound, hitch_bound)
    hitch[0] = start[3]
    states = np.column_stack([pts, yaw, hitch])
    states[0] = start
    states[-1, :2] = goal[:2]
    states[-1, 2] = float(unwrap_to(goal[2], yaw[-2]))
    steer = np.clip([steady_steer(h, vehicle) for h in hitch[:-1]], -steer_bound, steer_bound)
    return states, steer


class MissionOptimizer:
    """Builds the mission OCP for ``stages`` and a number of obstacle slots; solves it per route."""

    def __init__(self, settings, vehicle: VehicleParams, stages: int, n_obstacles: int,
                 hitch_fraction: float = 0.97, margin: float | None = None, steer_weight: float = 5.0):
        self.settings, self.vehicle = settings, vehicle
        self.M, self.K = int(stages), int(n_obstacles)
        self.hitch_bound = hitch_fraction * (settings.hitch_max - settings.hitch_margin)
        self.steer_bound = 0.9 * settings.steering_max
        self.margin = settings.safety_margin + 0.2 if margin is None else margin
        self._build(steer_weight)

    def _build(self, steer_weight: float) -> None:
        s, veh, M, K = self.settings, self.vehicle, self.M, self.K
        f = rates_casadi(veh)
        X = ca.SX.sym("X", NX, M + 1)
        D = ca.SX.sym("D", M)
        S = ca.SX.sym("S", M + 1)
        T = ca.SX.sym("T")
        p_start = ca.SX.sym("start", NX)
        p_goal = ca.SX.sym("goal", 3)
        p_dir = ca.SX.sym("dir")
        p_obs = ca.SX.sym("obs", 3, K)
        h = T / M
        g, lbg, ubg = [], [], []

        def add(expr, lo, hi):
            g.append(expr)
            lbg.extend([lo] * expr.shape[0])
            ubg.extend([hi] * expr.shape[0])

        add(X[:, 0] - p_start, 0.0, 0.0)
        circles = circle_list(veh, s.tractor_circles, s.trailer_circles)
        rate_per_m = s.steer_rate_max / max(s.speed_max, 1e-6)
        cost = T
        for k in range(M):
            u = ca.vertcat(p_dir, D[k])
            xk = X[:, k]
            k1 = f(xk, u)
            k2 = f(xk + h / 2 * k1, u)
            k3 = f(xk + h / 2 * k2, u)
            k4 = f(xk + h * k3, u)
            add(X[:, k + 1] - (xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)), 0.0, 0.0)
            if k + 1 < M:
                dd = D[k + 1] - D[k]
                add(dd - 0.7 * rate_per_m * h, -ca.inf, 0.0)
                add(dd + 0.7 * rate_per_m * h, 0.0, ca.inf)
                cost += steer_weight * dd ** 2 / h
        add(X[0:3, M] - p_goal, 0.0, 0.0)
        for k in range(1, M + 1):
            if K:
                for cx, cy, radius in body_circle_centres(X[:, k], veh, circles):
                    for j in range(K):
                        dist = ca.sqrt((cx - p_obs[0, j]) ** 2 + (cy - p_obs[1, j]) ** 2 + 1e-9)
                        add(dist - (radius + p_obs[2, j] + self.margin) + S[k], 0.0, ca.inf)
        cost += 1.0e3 * ca.sum1(S)
        w = ca.vertcat(ca.vec(X), D, S, T)
        p = ca.vertcat(p_start, p_goal, p_dir, ca.vec(p_obs))
        nlp = {"x": w, "p": p, "f": cost, "g": ca.vertcat(*g)}
        opts = {"expand": True, "print_time": False, "error_on_fail": False,
                "ipopt": {"print_level": 0, "sb": "yes", "max_iter": 400, "tol": 1e-6,
                          "acceptable_tol": 1e-4, "mu_strategy": "adaptive", "linear_solver": "mumps"}}
        self._solver = ca.nlpsol("mission", "ipopt", nlp, opts)
        self._lbg, self._ubg = np.array(lbg, float), np.array(ubg, float)
        # variable bounds
        inf = np.inf
        lx = np.tile([-inf, -inf, -inf, -self.hitch_bound], (M + 1, 1))
        ux = np.tile([inf, inf, inf, self.hitch_bound], (M + 1, 1))
        (x0, x1), (y0, y1) = s.x_range, s.y_range
        lx[:, 0], ux[:, 0], lx[:, 1], ux[:, 1] = x0, x1, y0, y1
        self._lx, self._ux = lx, ux

    def solve(self, start: np.ndarray, goal: np.ndarray, direction: int, route: np.ndarray,
              obstacles: np.ndarray) -> MissionTrajectory | None:
        """The mission from ``start`` (4,) to ``goal`` (x, y, yaw) warm-started on ``route`` (K, 2)."""
        M, K = self.M, self.K
        start = np.asarray(start, float)
        states, steer = initial_guess(route, direction, start, np.asarray(goal, float), M, self.vehicle,
                                      self.hitch_bound, self.steer_bound)
        goal_yaw = states[-1, 2]
        length = float(np.sum(np.hypot(*np.diff(states[:, :2], axis=0).T)))
        obs = np.zeros((3, K))
        obs[0:2, :] = 1.0e4
        obstacles = np.asarray(obstacles, float).reshape(-1, 3)[:K]
        obs[:, :len(obstacles)] = obstacles.T
        lx, ux = self._lx.copy(), self._ux.copy()
        # the start may sit outside the bounds (a jackknife, a start at the box edge)
        lx[0], ux[0] = np.minimum(lx[0], start), np.maximum(ux[0], start)
        lbw = np.concatenate([lx.ravel(), np.full(M, -self.steer_bound), np.zeros(M + 1), [0.5 * length]])
        ubw = np.concatenate([ux.ravel(), np.full(M, self.steer_bound), np.full(M + 1, np.inf), [4.0 * length + 10.0]])
        w0 = np.concatenate([np.clip(states, lx, ux).ravel(), steer, np.zeros(M + 1), [length]])
        p = np.concatenate([start, [goal[0], goal[1], goal_yaw], [float(direction)], obs.T.ravel()])
        t0 = time.perf_counter()
        sol = self._solver(x0=w0, lbx=lbw, ubx=ubw, lbg=self._lbg, ubg=self._ubg, p=p)
        elapsed = time.perf_counter() - t0
        stats = self._solver.stats()
        if not stats.get("success", False):
            return None
        w = np.asarray(sol["x"]).ravel()
        nx = NX * (M + 1)
        X = w[:nx].reshape(M + 1, NX)
        D = w[nx:nx + M]
        S = w[nx + M:nx + M + M + 1]
        return MissionTrajectory(X, D, float(w[-1]), elapsed, int(stats.get("iter_count", -1)), float(np.max(S)))


def stages_for(route: np.ndarray) -> int:
    """Stage count for a route (K, 2): about :data:`STAGE_LENGTH` per stage, bucketed so that
    re-plans of similar length reuse a built problem."""
    length = float(np.sum(np.hypot(*np.diff(np.asarray(route, float)[:, :2], axis=0).T)))
    n = int(math.ceil(length / STAGE_LENGTH / 10.0)) * 10
    return int(min(max(n, MIN_STAGES), MAX_STAGES))


class RouteRefiner:
    """Turns coarse routes into feasible mission trajectories, keeping the built problems
    (one per stage count and obstacle-slot count) for re-plans."""

    def __init__(self, settings, vehicle: VehicleParams):
        self.settings, self.vehicle = settings, vehicle
        self._cache: dict[tuple[int, int], MissionOptimizer] = {}
        self.last: MissionTrajectory | None = None
        self.attempts = 0
        self.failures = 0

    def refine(self, start: np.ndarray, goal: np.ndarray, direction: int, route: np.ndarray,
               obstacles: np.ndarray) -> MissionTrajectory | None:
        obstacles = np.asarray(obstacles, float).reshape(-1, 3)
        key = (stages_for(route), 4 * int(math.ceil(len(obstacles) / 4)))
        if key not in self._cache:
            self._cache[key] = MissionOptimizer(self.settings, self.vehicle, *key)
        self.attempts += 1
        self.last = self._cache[key].solve(start, goal, direction, route, obstacles)
        if self.last is None:
            self.failures += 1
        return self.last
