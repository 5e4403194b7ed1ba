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
import threading
import time
from typing import Sequence

import casadi as ca
import numpy as np

from nmpc_planner.model import rates_casadi, rk4_step, steady_chain, steady_hitch, steady_steer
from nmpc_planner.ocp import circle_list, hitch_bounds, obstacle_clearances
from nmpc_planner.path import polyline_lengths, resample_polyline, unwrap_to
from tt_common.vehicle import VehicleParams

STAGE_LENGTH = 0.4
"""Target travel per stage [m]."""


@dataclasses.dataclass
class MissionTrajectory:
    """A feasible mission: ``states`` (M+1, 3 + N) and ``steer`` (M,) [rad] along the route."""

    states: np.ndarray
    steer: np.ndarray
    travel: float
    """Tractor travel over the mission [m]."""
    iterations: int
    max_slack: float
    """Largest obstacle-margin violation the solution needed [m] (0 when the margin holds)."""
    solves: int = 1
    """NLP solves it took (the stage-wise problem solves again when a screened-out obstacle came too close)."""


def resampled_guess(states: np.ndarray, steer: np.ndarray, start: np.ndarray, goal: np.ndarray, stages: int,
                    hitch_bound, steer_bound: float) -> tuple[np.ndarray, np.ndarray]:
    """States (M+1, 3 + N) and steering (M,) from a planned trajectory (the manoeuvre search's states
    (K, 3 + N), evenly spaced in tractor travel, and steering (K - 1,)): resampled to the stages,
    starting on ``start`` and ending on the goal's position and yaw."""
    states, steer = np.asarray(states, float), np.asarray(steer, float)
    k = np.linspace(0.0, len(states) - 1.0, stages + 1)
    out = np.column_stack([np.interp(k, np.arange(len(states)), states[:, c]) for c in range(states.shape[1])])
    u = np.interp(np.linspace(0.0, len(steer) - 1.0, stages), np.arange(len(steer)), steer)
    bound = np.broadcast_to(np.asarray(hitch_bound, float), (states.shape[1] - 3,))
    out[:, 3:] = np.clip(out[:, 3:], -bound, bound)
    return _pinned(out, start, goal), np.clip(u, -steer_bound, steer_bound)


def _pinned(states: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """``states`` (M+1, 3 + N) with the first row the start and the last on the goal's position and
    yaw (unwrapped next to the row before), in place."""
    states[0] = start
    states[-1, :2] = goal[:2]
    states[-1, 2] = float(unwrap_to(goal[2], states[-2, 2]))
    return states


def initial_guess(route: np.ndarray, direction: int, start: np.ndarray, goal: np.ndarray, stages: int,
                  vehicle: VehicleParams, hitch_bound, steer_bound: float) -> tuple[np.ndarray, np.ndarray]:
    """States (M+1, 3 + N) and steering (M,) from the coarse route: tangent yaw, the steady hitches of
    each point's curvature (each within its ``hitch_bound``: a number, or one per trailer)."""
    pts, _ = resample_polyline(route, stages + 1)
    d = np.gradient(pts, axis=0)
    travel_heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    ds = np.maximum(np.hypot(*d.T), 1e-9)
    curvature = np.gradient(travel_heading) / ds
    yaw = travel_heading + (0.0 if direction > 0 else math.pi)
    yaw = np.unwrap(np.concatenate([[start[2]], yaw[1:]]))
    if vehicle.n_trailers == 1:
        hitch = np.clip([steady_hitch(direction * k, vehicle) for k in curvature], -hitch_bound, hitch_bound)
        hitch[0] = start[3]
        steer = np.array([steady_steer(h, vehicle) for h in hitch[:-1]])
    else:       # the whole chain's steady turn
        chain = [steady_chain(direction * k, vehicle) for k in curvature]
        bound = np.broadcast_to(np.asarray(hitch_bound, float), (vehicle.n_trailers,))
        hitch = np.clip([c[0] for c in chain], -bound, bound)
        steer = np.array([c[1] for c in chain[:-1]])
    states = _pinned(np.column_stack([pts, yaw, hitch]), start, goal)
    return states, np.clip(steer, -steer_bound, steer_bound)


HITCH_FRACTION = 0.97
"""A route keeps each hitch within this fraction of the OCP's bound (its limit less ``hitch_margin``)."""
ROUTE_MARGIN = 0.2
"""A route keeps this much clearance beyond the safety margin [m] (room for the tracker)."""
RATE_FRACTION = 0.7
"""Share of the steering-rate limit (per metre of travel) that a route may use; the tracker keeps the rest."""
SLACK_WEIGHT = 1.0e3
"""Cost per metre of obstacle-margin slack, per stage."""
STAGE_OBSTACLES = 3
"""Obstacle slots per stage in the stage-wise problem: each stage keeps the clearance rows of the slots
nearest to it, which is all a route's stage comes near; the others are checked on the solution."""
SCREEN_TOLERANCE = 1e-5
"""How far [m] a solution may violate the route margin of an obstacle its stages left out."""
FATROP_MU_INIT = 1e-2
"""fatrop's initial barrier parameter: the warm start from the coarse route is close enough that
fatrop's default (0.1) only adds iterations (about three times as many on the paper's obstacle
missions, to the same solution)."""


FATROP_MAX_ITER = 150
"""fatrop's iteration cap: converging routes take 10-50 iterations (rarely up to 120); a route it has
not solved by then is left to IPOPT or to the next initial guess, so a hopeless guess costs about
0.5 s instead of 1.5 s."""


class MissionOptimizer:
    """Builds the mission OCP for ``stages`` and a number of obstacle slots; solves it per route with
    IPOPT (the total travel ``T`` is one variable that all stages share)."""

    solver = "ipopt"

    def __init__(self, settings, vehicle: VehicleParams, stages: int, n_obstacles: int,
                 hitch_fraction: float = HITCH_FRACTION, margin: float | None = None, steer_weight: float = 5.0):
        self.settings, self.vehicle = settings, vehicle
        self.M, self.K = int(stages), int(n_obstacles)
        self.nx = vehicle.state_size
        self.hitch_bounds = route_hitch_bounds(settings, vehicle, hitch_fraction)
        """The bound on each |hitch| [rad] along a route, front to back."""
        self.steer_bound = route_steer_bound(settings)
        self.margin = settings.safety_margin + ROUTE_MARGIN if margin is None else margin
        self._build(steer_weight)

    def _build(self, steer_weight: float) -> None:
        s, veh, M, K, NX = self.settings, self.vehicle, self.M, self.K, self.nx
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
        # one stage as a CasADi Function, mapped over the horizon (fast to build for long missions)
        xs, ds, hs, dirs = ca.SX.sym("x", NX), ca.SX.sym("d"), ca.SX.sym("h"), ca.SX.sym("dir")
        step = ca.Function("step", [xs, ds, hs, dirs], [rk4_step(f, xs, ca.vertcat(dirs, ds), hs)])
        gaps = X[:, 1:] - step.map(M)(X[:, :-1], D.T, h, p_dir)
        rate_per_m = route_steer_rate(s)
        dd = D[1:] - D[:-1]
        g = [ca.vec(X[:, 0] - p_start), ca.vec(gaps), dd - rate_per_m * h, dd + rate_per_m * h, X[0:3, M] - p_goal]
        lbg = [np.zeros(NX), np.zeros(NX * M), np.full(M - 1, -np.inf), np.zeros(M - 1), np.zeros(3)]
        ubg = [np.zeros(NX), np.zeros(NX * M), np.zeros(M - 1), np.full(M - 1, np.inf), np.zeros(3)]
        cost = T + steer_weight * ca.sumsqr(dd) / h
        if K:
            circles = circle_list(veh, s.tractor_circles, s.trailer_circles)
            ss, obs = ca.SX.sym("s"), ca.SX.sym("o", 3, K)
            rows = [c + ss for c in obstacle_clearances(xs, veh, circles, obs, self.margin)]
            clear = ca.Function("clear", [xs, ss, obs], [ca.vertcat(*rows)])
            g.append(ca.vec(clear.map(M)(X[:, 1:], S[1:].T, p_obs)))
            lbg.append(np.zeros(len(rows) * M))
            ubg.append(np.full(len(rows) * M, np.inf))
        cost += SLACK_WEIGHT * ca.sum1(S)
        w = ca.vertcat(ca.vec(X), D, S, T)
        p = ca.vertcat(p_start, p_goal, p_dir, ca.vec(p_obs))
        nlp = {"x": w, "p": p, "f": cost, "g": ca.vertcat(*g)}
        opts = {"expand": True, "print_time": False, "error_on_fail": False,
                "ipopt": {"print_level": 0, "sb": "yes", "max_iter": 400, "tol": 1e-6,
                          "acceptable_tol": 1e-4, "mu_strategy": "adaptive", "linear_solver": "mumps"}}
        self._solver = ca.nlpsol("mission", "ipopt", nlp, opts)
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)

    def _state_box(self, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bounds (M+1, 3 + N) of the vehicle states: the position box, the hitch bounds; the first row
        widened to hold the start, which may sit outside them (a jackknife, a start at the box edge)."""
        (x0, x1), (y0, y1), inf = self.settings.x_range, self.settings.y_range, np.inf
        bounds = np.asarray(self.hitch_bounds)
        lx = np.tile(np.concatenate([[x0, y0, -inf], -bounds]), (self.M + 1, 1))
        ux = np.tile(np.concatenate([[x1, y1, inf], bounds]), (self.M + 1, 1))
        lx[0], ux[0] = np.minimum(lx[0], start), np.maximum(ux[0], start)
        return lx, ux

    @staticmethod
    def _travel(length: float) -> tuple[float, float, float]:
        """Lower bound, upper bound and first guess [m] of the total travel of a coarse route of ``length``."""
        return max(0.5 * length, 0.5), 4.0 * length + 10.0, max(length, 0.5)

    def _inputs(self, start, goal, direction: int, route, obstacles, guess=None):
        """``(start, states, steer, length, head, slots)``: the warm start from the coarse route (or from
        ``guess``, ``(states, steer, travel)`` of a planned trajectory), its length (the tractor
        travel of a guess), the parameters before the obstacles (start, goal, direction) and the
        obstacle slots (K, 3) rows ``x, y, radius`` (slots beyond the given obstacles sit far away)."""
        start = np.asarray(start, float)
        if guess is not None:
            states, steer = resampled_guess(guess[0], guess[1], start, np.asarray(goal, float), self.M,
                                            np.asarray(self.hitch_bounds), self.steer_bound)
            length = max(float(guess[2]), float(polyline_lengths(states)[-1]))
        else:
            states, steer = initial_guess(route, direction, start, np.asarray(goal, float), self.M, self.vehicle,
                                          np.asarray(self.hitch_bounds), self.steer_bound)
            length = float(polyline_lengths(states)[-1])
        slots = np.zeros((self.K, 3))
        slots[:, 0:2] = 1.0e4
        obstacles = np.asarray(obstacles, float).reshape(-1, 3)[:self.K]
        slots[:len(obstacles)] = obstacles
        head = np.concatenate([start, [goal[0], goal[1], states[-1, 2]], [float(direction)]])
        return start, states, steer, length, head, slots

    def solve(self, start: np.ndarray, goal: np.ndarray, direction: int, route: np.ndarray,
              obstacles: np.ndarray, guess=None) -> MissionTrajectory | None:
        """The mission from ``start`` (3 + N,) to ``goal`` (x, y, yaw) warm-started on ``route`` (K, 2), or
        on ``guess`` (see :meth:`_inputs`)."""
        M, NX = self.M, self.nx
        start, states, steer, length, head, slots = self._inputs(start, goal, direction, route, obstacles, guess)
        lx, ux = self._state_box(start)
        t_lo, t_hi, t_guess = self._travel(length)
        lbw = np.concatenate([lx.ravel(), np.full(M, -self.steer_bound), np.zeros(M + 1), [t_lo]])
        ubw = np.concatenate([ux.ravel(), np.full(M, self.steer_bound), np.full(M + 1, np.inf), [t_hi]])
        w0 = np.concatenate([np.clip(states, lx, ux).ravel(), steer, np.zeros(M + 1), [t_guess]])
        sol = self._solver(x0=w0, lbx=lbw, ubx=ubw, lbg=self._lbg, ubg=self._ubg,
                           p=np.concatenate([head, slots.ravel()]))
        stats = self._solver.stats()
        if not stats.get("success", False):
            return None
        w = np.asarray(sol["x"]).ravel()
        nx = NX * (M + 1)
        X = w[:nx].reshape(M + 1, NX)
        D = w[nx:nx + M]
        S = w[nx + M:nx + M + M + 1]
        return MissionTrajectory(X, D, float(w[-1]), int(stats.get("iter_count", -1)), float(np.max(S)))


class StagewiseMission(MissionOptimizer):
    """The same mission problem stated stage-wise, as an optimal control problem with the structure
    that fatrop's Riccati recursion exploits, solved by fatrop.

    The state of stage k is ``z_k = (x_k, d_{k-1}, T, s_k)``: the vehicle state, the previous
    steering (for the rate limit), the total travel carried along as a constant state (instead of
    one variable coupling all stages), the stage's obstacle slack (set by the previous stage's
    control); the control is ``(d_k, s_{k+1})``. Same cost, constraints and solution as
    :class:`MissionOptimizer`'s problem, except that each stage states the clearance of its
    :data:`STAGE_OBSTACLES` nearest obstacle slots only (the rest are checked on the solution): an
    interior-point iteration's work grows with the inequality rows, and a stage of a route comes near
    a few obstacles at most."""

    solver = "fatrop"
    SCREEN_ROUNDS = 3
    """Solves of one route at most: the first, and re-solves after a screened-out obstacle came too close."""

    @property
    def NZ(self) -> int:
        """Size of a stage state: the vehicle's, the previous steering, the travel, the slack."""
        return self.nx + 3

    def _build(self, steer_weight: float) -> None:
        s, veh, M, K, NZ, NX = self.settings, self.vehicle, self.M, self.K, self.NZ, self.nx
        self.J = J = min(K, STAGE_OBSTACLES)
        f = rates_casadi(veh)
        p_start, p_goal, p_dir = ca.SX.sym("start", NX), ca.SX.sym("goal", 3), ca.SX.sym("dir")
        p_obs = ca.SX.sym("obs", 3 * J, M)   # column k - 1: the obstacles of stage k
        rate_per_m = route_steer_rate(s)
        # one stage's dynamics and clearance rows as Functions, called per stage (fast to build)
        zs, vs, dirs = ca.SX.sym("z", NZ), ca.SX.sym("v", 2), ca.SX.sym("dir")
        x_next = rk4_step(f, zs[:NX], ca.vertcat(dirs, vs[0]), zs[NX + 1] / M)
        step = ca.Function("step", [zs, vs, dirs], [ca.vertcat(x_next, vs[0], zs[NX + 1], vs[1])])
        clear = None
        if K:
            circles = circle_list(veh, s.tractor_circles, s.trailer_circles)
            obs = ca.SX.sym("o", 3 * J)
            rows_j = obstacle_clearances(zs[:NX], veh, circles, ca.reshape(obs, 3, J), self.margin)
            clear = ca.Function("clear", [zs, obs], [ca.vertcat(*rows_j) + zs[NX + 2]])
            # every slot's clearance per circle, to choose each stage's obstacles and to check them all
            xs, obs_k = ca.SX.sym("x", NX), ca.SX.sym("o", 3, K)
            every = ca.Function("every", [xs, obs_k],
                                [ca.vertcat(*obstacle_clearances(xs, veh, circles, obs_k, self.margin))])
            self._every, self._circles = every.map(M + 1), len(circles)
        # variables z_0, v_0, z_1, ..., z_M; per stage the dynamics gap first, then its path rows
        z = ca.SX.sym("z0", NZ)
        w, g, lbg, ubg, cost = [z], [], [], [], 0

        def rows(expr, lo, hi) -> None:
            g.append(expr)
            lbg.append(np.broadcast_to(lo, expr.shape[0]))
            ubg.append(np.broadcast_to(hi, expr.shape[0]))

        for k in range(M):
            v = ca.SX.sym(f"v{k}", 2)
            z_next = ca.SX.sym(f"z{k + 1}", NZ)
            w += [v, z_next]
            rows(z_next - step(z, v, p_dir), 0.0, 0.0)
            if k == 0:   # the start; no previous steering, no slack
                rows(ca.vertcat(z[:NX + 1], z[NX + 2]) - ca.vertcat(p_start, 0.0, 0.0), 0.0, 0.0)
            else:
                h = z[NX + 1] / M
                dd = v[0] - z[NX]
                rows(ca.vertcat(dd - rate_per_m * h, dd + rate_per_m * h), [-np.inf, 0.0], [0.0, np.inf])
                cost += steer_weight * dd ** 2 / h
                if K:
                    rows(clear(z, p_obs[:, k - 1]), 0.0, np.inf)
            cost += SLACK_WEIGHT * v[1]
            z = z_next
        rows(z[0:3] - p_goal, 0.0, 0.0)
        if K:
            rows(clear(z, p_obs[:, M - 1]), 0.0, np.inf)
        cost += z[NX + 1]
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)
        nlp = {"x": ca.vertcat(*w), "p": ca.vertcat(p_start, p_goal, p_dir, ca.vec(p_obs)), "f": cost,
               "g": ca.vertcat(*g)}
        self._solver = ca.nlpsol("mission_fatrop", "fatrop", nlp, {
            "expand": True, "print_time": False, "error_on_fail": False, "structure_detection": "auto",
            "equality": [bool(lo == hi) for lo, hi in zip(self._lbg, self._ubg)],
            "fatrop": {"print_level": 0, "max_iter": FATROP_MAX_ITER, "tol": 1e-6, "mu_init": FATROP_MU_INIT}})

    def _bounds(self, start: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds (z_0, v_0, z_1, ..., z_M stacked): the vehicle states' box, the travel's
        bounds, the slack non-negative."""
        M, inf = self.M, np.inf
        lx, ux = self._state_box(start)
        t_lo, t_hi, _ = self._travel(length)
        lz = np.column_stack([lx, np.full(M + 1, -inf), np.full(M + 1, t_lo), np.zeros(M + 1)])
        uz = np.column_stack([ux, np.full(M + 1, inf), np.full(M + 1, t_hi), np.full(M + 1, inf)])
        lv = np.tile([-self.steer_bound, 0.0], (M, 1))
        uv = np.tile([self.steer_bound, inf], (M, 1))
        return self._stack(lz, lv), self._stack(uz, uv)

    def _stack(self, z: np.ndarray, v: np.ndarray) -> np.ndarray:
        """z (M+1, NZ) and v (M, 2) in the variable order z_0, v_0, z_1, ..., z_M."""
        return np.concatenate([np.hstack([z[:-1], v]).ravel(), z[-1]])

    def _states(self, w: np.ndarray) -> np.ndarray:
        """The stage states z (M+1, NZ) of a solution vector."""
        head = w[:-self.NZ].reshape(self.M, self.NZ + 2)
        return np.vstack([head[:, :self.NZ], w[-self.NZ:]])

    def clearances(self, z: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
        """(K, M+1): per obstacle slot and stage, the clearance of the closest covering circle less the
        route margin (>= 0 where the margin holds), for the stage states ``z`` (M+1, NZ) or (M+1, 3 + N)."""
        rows = np.asarray(self._every(z[:, :self.nx].T, obstacles.T))
        return rows.reshape(self._circles, self.K, self.M + 1).min(axis=0)

    def _stage_obstacles(self, clearances: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
        """Per stage 1..M the :data:`STAGE_OBSTACLES` slots of the least ``clearances`` (K, M+1, from
        :meth:`clearances`), as the parameter block (3 J, M)."""
        nearest = np.argsort(clearances[:, 1:], axis=0, kind="stable")[:self.J]
        return obstacles[nearest.T].reshape(self.M, 3 * self.J).T

    def solve(self, start: np.ndarray, goal: np.ndarray, direction: int, route: np.ndarray,
              obstacles: np.ndarray, guess=None) -> MissionTrajectory | None:
        """As :meth:`MissionOptimizer.solve`. Each stage holds the clearance rows of its
        :data:`STAGE_OBSTACLES` nearest slots only (nearest to the warm start); the solution is then
        checked against every slot, and solved again from itself, each stage with the slots nearest to
        it, while one that was left out violates the margin (at most :attr:`SCREEN_ROUNDS` solves;
        None when the last still does)."""
        M, NX = self.M, self.nx
        start, states, steer, length, head, slots = self._inputs(start, goal, direction, route, obstacles, guess)
        lbw, ubw = self._bounds(start, length)
        z0 = np.column_stack([states, np.concatenate([[0.0], steer]), np.full(M + 1, self._travel(length)[2]),
                              np.zeros(M + 1)])
        w = np.clip(self._stack(z0, np.column_stack([steer, np.zeros(M)])), lbw, ubw)
        screened = 0 < self.J < self.K
        if not self.K:
            stage_obs = np.zeros((0, M))
        elif not screened:
            stage_obs = np.tile(slots.ravel()[:, None], (1, M))
        else:
            stage_obs = self._stage_obstacles(self.clearances(self._states(w), slots), slots)
        iterations = 0
        for solves in range(1, self.SCREEN_ROUNDS + 1):
            sol = self._solver(x0=w, lbx=lbw, ubx=ubw, lbg=self._lbg, ubg=self._ubg,
                               p=np.concatenate([head, stage_obs.T.ravel()]))
            stats = self._solver.stats()
            iterations += int(stats.get("iter_count", 0))
            if not stats.get("success", False):
                return None
            w = np.asarray(sol["x"]).ravel()
            z = self._states(w)
            if screened:
                clearances = self.clearances(z, slots)
                if np.min(clearances[:, 1:] + z[1:, NX + 2]) < -SCREEN_TOLERANCE:
                    stage_obs = self._stage_obstacles(clearances, slots)
                    continue
            return MissionTrajectory(z[:, :NX], z[1:, NX], float(z[0, NX + 1]), iterations,
                                     float(np.max(z[:, NX + 2])), solves)
        return None


def route_hitch_bounds(settings, vehicle: VehicleParams, fraction: float = HITCH_FRACTION) -> tuple[float, ...]:
    """The bound on each |hitch| [rad] a route keeps, front to back: ``fraction`` of the OCP's
    (:func:`nmpc_planner.ocp.hitch_bounds`)."""
    return tuple(fraction * bound for bound in hitch_bounds(settings, vehicle))


STEER_FRACTION = 0.9
"""A route steers within this fraction of ``steering_max``."""


def route_steer_bound(settings) -> float:
    """The bound on |steering| a route keeps [rad]: :data:`STEER_FRACTION` of ``steering_max``."""
    return STEER_FRACTION * settings.steering_max


def route_steer_rate(settings) -> float:
    """The bound on the steering's change per metre of tractor travel a route keeps [rad/m]:
    :data:`RATE_FRACTION` of the rate limit at ``speed_max``."""
    return RATE_FRACTION * settings.steer_rate_max / max(settings.speed_max, 1e-6)


ROUTE_SOLVERS = {"ipopt": MissionOptimizer, "fatrop": StagewiseMission}
"""The mission problem per ``planner.route_solver``."""


STAGE_BUCKETS = (60, 120, 180, 240)
"""Stage counts the problem is built for (the travel per stage is a variable, so a route of any
length fits any count; the bucket keeps a stage near :data:`STAGE_LENGTH`)."""


def stages_for(route: np.ndarray) -> int:
    """Stage count for a route (K, 2): the smallest bucket with stages of at most
    :data:`STAGE_LENGTH`, the largest for longer routes."""
    length = float(polyline_lengths(route)[-1])
    return next((m for m in STAGE_BUCKETS if length / m <= STAGE_LENGTH), STAGE_BUCKETS[-1])


def nearest_to_route(obstacles: np.ndarray, route: np.ndarray, count: int) -> np.ndarray:
    """The ``count`` obstacles (K, 3) whose edges come closest to the route polyline."""
    obstacles = np.asarray(obstacles, float).reshape(-1, 3)
    if len(obstacles) <= count:
        return obstacles
    pts = np.asarray(route, float)[:, :2]
    d = np.array([np.min(np.hypot(pts[:, 0] - ox, pts[:, 1] - oy)) - r for ox, oy, r in obstacles])
    return obstacles[np.argsort(d)[:count]]


class RouteRefiner:
    """Turns coarse routes into feasible mission trajectories. One problem is built per stage
    bucket (lazily, or all at once by :meth:`prepare`), with ``planner.max_obstacles`` slots
    filled by the obstacles nearest to the route, for ``planner.route_solver``; when fatrop does
    not converge, IPOPT solves the route (its problem is built on the first such route)."""

    def __init__(self, settings, vehicle: VehicleParams):
        self.settings, self.vehicle = settings, vehicle
        self.slots = max(1, int(settings.max_obstacles))
        self.solver = settings.route_solver
        self._cache: dict[tuple[str, int], MissionOptimizer] = {}
        self.attempts = 0
        self.failures = 0
        self.fallbacks = 0
        """Routes that fatrop did not solve and IPOPT was asked to."""
        self.solve_times: list[float] = []
        self.last = ""
        """The last refinement in words: solver, travel, iterations, largest slack (or that it failed)."""
        self._lock = threading.Lock()

    def _optimizer(self, stages: int, solver: str | None = None) -> MissionOptimizer:
        key = (solver or self.solver, stages)
        if key not in self._cache:
            self._cache[key] = ROUTE_SOLVERS[key[0]](self.settings, self.vehicle, stages, self.slots)
        return self._cache[key]

    def prepare(self, buckets: Sequence[int] = STAGE_BUCKETS) -> float:
        """Build these buckets' problems now (a node builds them in the background once it is up, so
        that a re-plan costs a solve only; one not built yet is built when a route first needs it).
        Returns the wall time spent [s]."""
        t0 = time.perf_counter()
        with self._lock:
            for m in buckets:
                self._optimizer(m)
        return time.perf_counter() - t0

    def refine(self, start: np.ndarray, goal: np.ndarray, direction: int, route: np.ndarray,
               obstacles: np.ndarray, fallback: bool = True, guess=None) -> MissionTrajectory | None:
        """The refined trajectory, or None. Thread-safe: one solve at a time (a planner node runs
        re-plans on a worker thread while a stall re-plan may come from the control thread).
        ``fallback`` False: no IPOPT solve after a failed fatrop one (the caller has other guesses).
        ``guess``: ``(states, steer, travel)`` of a planned trajectory to start from instead of ``route``'s."""
        with self._lock:
            stages = stages_for(route)
            obstacles = nearest_to_route(obstacles, route, self.slots)
            self.attempts += 1
            t0 = time.perf_counter()
            solver = self.solver
            trajectory = self._optimizer(stages).solve(start, goal, direction, route, obstacles, guess)
            if trajectory is None and self.solver != "ipopt" and fallback:
                self.fallbacks += 1
                solver = f"ipopt after {self.solver}"
                trajectory = self._optimizer(stages, "ipopt").solve(start, goal, direction, route, obstacles, guess)
            self.solve_times.append(time.perf_counter() - t0)
            self.last = (f"{solver}: {stages} stages, travel {trajectory.travel:.1f} m, {trajectory.iterations} "
                         f"iterations" + (f" in {trajectory.solves} solves" if trajectory.solves > 1 else "") +
                         f", largest slack {trajectory.max_slack:.3f} m" if trajectory is not None
                         else f"{solver}: not solved, the coarse route kept")
            if trajectory is None:
                self.failures += 1
            return trajectory
