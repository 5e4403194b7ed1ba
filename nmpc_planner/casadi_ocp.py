"""The OCP of :mod:`nmpc_planner.ocp` transcribed with CasADi, and the backends that solve it as an NLP.

:class:`CasadiOcp` builds the NLP once (direct multiple shooting: states and inputs are variables,
ordered stage by stage so that structure-exploiting solvers such as fatrop detect the OCP structure;
direct single shooting: inputs only, states by forward simulation) and owns what every CasADi backend
shares: the parameter vector, the variable bounds, the warm start shifted by one control period. A
backend adds how one control step is solved: :class:`IpoptBackend`, :class:`FatropBackend`,
:class:`SqpBackend` and :class:`SqpRtiBackend` call a CasADi ``nlpsol``; the real-time iterations are in
:mod:`nmpc_planner.rti`.
"""

from __future__ import annotations

import abc
import math
import time

import casadi as ca
import numpy as np

from nmpc_planner.model import NU
from nmpc_planner.ocp import ControlBackend, NmpcSettings, SolveResult, obstacle_clearances
from tt_common.vehicle import VehicleParams


class CasadiOcp(ControlBackend):
    """The NLP built once; :meth:`solve` updates its parameters and warm-starts it. A subclass says how
    the NLP is solved (:meth:`_make_solver`) and runs one control step's solve (:meth:`_iterate`)."""

    terminal_in_last_stage = False
    """x_N's constraints and slack stated in the last stage (on F(x_{N-1}, u_{N-1})), as hpipm's stage
    structure needs; otherwise after x_N (fatrop's structure detection; qrqp is more reliable so)."""
    keep_warm_on_failure = False
    """After a failed solve, start the next from the last good plan shifted once more (the real-time
    iterations: a QP's active set from scratch is what tends to fail again) instead of cold."""

    def __init__(self, settings: NmpcSettings, vehicle: VehicleParams):
        super().__init__(settings, vehicle)
        self._build()
        self._warm: dict[str, np.ndarray] | None = None

    @abc.abstractmethod
    def _make_solver(self, nlp: dict) -> ca.Function:
        """The solver of the NLP ``{"x", "p", "f", "g"}`` (called once, at the end of :meth:`_build`)."""

    @abc.abstractmethod
    def _iterate(self, w: np.ndarray, p: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray, t0: float,
                 lbw: np.ndarray, ubw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, str, bool, int]:
        """One control step's solve from the warm start ``w`` and multipliers: ``(w, lam_x, lam_g, cost,
        status, success, iterations)``."""

    # -- symbolic pieces ------------------------------------------------------------------
    def _build(self) -> None:
        s, N, K, NX = self.settings, self.N, self.K, self.nx
        soft = s.soft_constraints
        terminal_in_last_stage = self.terminal_in_last_stage
        n_slack = 2 if soft else 0  # [state-constraint slack, obstacle slack] per stage

        # parameters
        p_x0 = ca.SX.sym("x0", NX)
        p_uprev = ca.SX.sym("u_prev", NU)
        p_ref = ca.SX.sym("ref", NX, N + 1)
        p_uref = ca.SX.sym("uref", NU, N)
        # each stage's obstacle rows x, y, radius at the stage's time (ControlBackend.obstacle_rows)
        p_obs = ca.SX.sym("obs", 3 * K, N + 1)
        params = ca.vertcat(p_x0, p_uprev, ca.vec(p_ref), ca.vec(p_uref), ca.vec(p_obs))
        obs_at = lambda k: ca.reshape(p_obs[:, k], 3, K)   # noqa: E731
        self._n_params = params.shape[0]

        Q = ca.diag(ca.DM([s.weight_position, s.weight_position, s.weight_yaw] + [s.weight_hitch] * (NX - 3)))
        R = ca.diag(ca.DM([s.weight_speed, s.weight_steer]))
        Rd = ca.diag(ca.DM([s.weight_speed_rate, s.weight_steer_rate]))
        P = s.terminal_weight_scale * Q
        du_max = ca.DM([s.accel_max * s.dt, s.steer_rate_max * s.dt])
        # the first stage's input follows the last applied one by one control period, not by dt
        du_first = ca.DM([s.accel_max * s.period, s.steer_rate_max * s.period])

        w, lbw, ubw = [], [], []
        g, lbg, ubg = [], [], []
        self._idx: dict[str, list[tuple[int, int]]] = {"x": [], "u": [], "s": []}
        offset = 0

        def add_var(sym, lb, ub, kind):
            nonlocal offset
            w.append(sym)
            lbw.extend(lb)
            ubw.extend(ub)
            self._idx[kind].append((offset, offset + sym.shape[0]))
            offset += sym.shape[0]

        inf = float("inf")
        cost = 0
        # the cost again as least squares plus a linear slack term, cost = |resid|^2 + lin_cost (single
        # shooting's real-time iteration takes its Gauss-Newton Hessian from the residuals)
        resid: list = []
        lin_cost = 0
        sq = lambda m: ca.sqrt(ca.diag(m))   # noqa: E731  the weights are diagonal
        sw = math.sqrt(s.slack_weight)
        multiple = s.shooting == "multiple"
        x_k = None
        # multiple shooting: the stage state is z_k = (x_k, u_{k-1}) so that the rate limit
        # u_k - u_{k-1} is a function of stage k only
        if multiple:
            z0 = ca.SX.sym("Z0", NX + NU)
            add_var(z0, [-inf] * (NX + NU), [inf] * (NX + NU), "x")
            x_k, u_prev = z0[:NX], z0[NX:]
        else:
            x_k, u_prev = p_x0, p_uprev
        init_constraint = multiple
        for k in range(N):
            u_k = ca.SX.sym(f"U{k}", NU)
            add_var(u_k, [-s.speed_max, -s.steering_max], [s.speed_max, s.steering_max], "u")
            s_k = s_N = None
            if soft:
                s_k = ca.SX.sym(f"S{k}", n_slack)
                add_var(s_k, [0.0] * n_slack, [inf] * n_slack, "s")
                if k == N - 1 and terminal_in_last_stage:   # x_N's slack, a control of the last stage
                    s_N = ca.SX.sym("SN", n_slack)
                    add_var(s_N, [0.0] * n_slack, [inf] * n_slack, "s")
                    cost += s.slack_weight * (ca.sum1(s_N) + ca.sumsqr(s_N))
                    resid.append(sw * s_N)
                    lin_cost += s.slack_weight * ca.sum1(s_N)
            x_next = self._F(x_k, u_k)
            e = x_k - p_ref[:, k]
            eu = u_k - p_uref[:, k]
            du = u_k - u_prev
            cost += ca.mtimes([e.T, Q, e]) + ca.mtimes([eu.T, R, eu]) + ca.mtimes([du.T, Rd, du])
            resid += [sq(Q) * e, sq(R) * eu, sq(Rd) * du]
            if soft:
                cost += s.slack_weight * (ca.sum1(s_k) + ca.sumsqr(s_k))
                resid.append(sw * s_k)
                lin_cost += s.slack_weight * ca.sum1(s_k)
            x_cur, u_cur_prev = x_k, u_prev
            if multiple:
                # dynamics gap first, then the path constraints of stage k (fatrop's structure detection)
                z_k = ca.SX.sym(f"Z{k + 1}", NX + NU)
                add_var(z_k, [-inf] * (NX + NU), [inf] * (NX + NU), "x")
                g.append(z_k - ca.vertcat(x_next, u_k))   # fatrop wants x_{k+1} - F(x_k, u_k)
                lbg.extend([0.0] * (NX + NU))
                ubg.extend([0.0] * (NX + NU))
                x_k, u_prev = z_k[:NX], z_k[NX:]
            else:
                x_k, u_prev = x_next, u_k
            if init_constraint:
                g.append(z0 - ca.vertcat(p_x0, p_uprev))
                lbg.extend([0.0] * (NX + NU))
                ubg.extend([0.0] * (NX + NU))
                init_constraint = False
            # input-rate limit of stage k
            g.append(u_k - u_cur_prev)
            du_k = du_first if k == 0 else du_max
            lbg.extend([-float(v) for v in np.asarray(du_k).ravel()])
            ubg.extend([float(v) for v in np.asarray(du_k).ravel()])
            # state constraints on x_k for k >= 1 (x_0 is given)
            if k >= 1:
                self._state_constraints(x_cur, s_k, obs_at(k), g, lbg, ubg)
            if k == N - 1 and terminal_in_last_stage:
                # x_N's constraints, stated on F(x_{N-1}, u_{N-1}) (= x_N by the dynamics) so that they
                # and their slack belong to the last stage, as hpipm's stage structure needs
                self._state_constraints(x_next, s_N, obs_at(N), g, lbg, ubg)
        # terminal stage
        if not terminal_in_last_stage:
            # x_N's slack after x_N (fatrop detects this; qrqp is markedly more reliable with it)
            if soft:
                s_N = ca.SX.sym("SN", n_slack)
                add_var(s_N, [0.0] * n_slack, [inf] * n_slack, "s")
                cost += s.slack_weight * (ca.sum1(s_N) + ca.sumsqr(s_N))
                resid.append(sw * s_N)
                lin_cost += s.slack_weight * ca.sum1(s_N)
            self._state_constraints(x_k, s_N, obs_at(N), g, lbg, ubg)
        e_N = x_k - p_ref[:, N]
        cost += ca.mtimes([e_N.T, P, e_N])
        resid.append(sq(P) * e_N)
        self._resid, self._lin_cost, self._cost, self._params = ca.vertcat(*resid), lin_cost, cost, params
        if s.terminal_constraint == "equality":
            g.append(e_N)
            lbg.extend([0.0] * NX)
            ubg.extend([0.0] * NX)
        elif s.terminal_constraint == "region":
            g.append(ca.sumsqr(e_N[:2]))
            lbg.append(-inf)
            ubg.append(s.terminal_tolerance ** 2)

        self._w = ca.vertcat(*w)
        self._yaw_idx = np.array([a + 2 for a, _ in self._idx["x"]], dtype=int)   # yaw of each stage state
        self._gather_indices()
        self._lbw = np.array(lbw, dtype=float)
        self._ubw = np.array(ubw, dtype=float)
        self._lbg = np.array(lbg, dtype=float)
        self._ubg = np.array(ubg, dtype=float)
        self._n_w = self._w.shape[0]
        nlp = {"x": self._w, "p": params, "f": cost, "g": ca.vertcat(*g)}
        # predicted state trajectory as a function of the variables (needed for single shooting)
        self._traj = ca.Function("traj", [self._w, params], [self._state_trajectory(p_x0)])
        self._solver = self._make_solver(nlp)

    def _state_trajectory(self, p_x0: ca.SX) -> ca.SX:
        if self.settings.shooting == "multiple":
            return ca.horzcat(*[self._w[a:a + self.nx] for a, b in self._idx["x"]])
        xs = [p_x0]
        for a, b in self._idx["u"]:
            xs.append(self._F(xs[-1], self._w[a:b]))
        return ca.horzcat(*xs)

    def _state_constraints(self, x, slack, p_obs, g, lbg, ubg) -> None:
        """The hitch, box and obstacle rows of a stage's state ``x`` against that stage's obstacle
        rows ``p_obs`` (3, K)."""
        s = self.settings
        inf = float("inf")
        s_state = slack[0] if slack is not None else 0
        s_obs = slack[1] if slack is not None else 0
        # hitch and position box, as h(x) + slack >= 0 so each is a single-sided row
        hitches = [expr for i, bound in enumerate(self.hitch_bounds) for expr in (bound - x[3 + i], bound + x[3 + i])]
        for expr in (*hitches,
                     x[0] - s.x_range[0], s.x_range[1] - x[0],
                     x[1] - s.y_range[0], s.y_range[1] - x[1]):
            g.append(expr + s_state)
            lbg.append(0.0)
            ubg.append(inf)
        if self.K == 0:
            return
        for clearance in obstacle_clearances(x, self.vehicle, self.circles, p_obs, s.safety_margin):
            g.append(clearance + s_obs)
            lbg.append(0.0)
            ubg.append(inf)

    # -- numeric ---------------------------------------------------------------------
    def reset(self) -> None:
        self._warm = None
        self.remember_plan(None)

    def bounds(self, fixed_speed: float | None = None, no_retreat: int = 0,
               speed_now: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the variables, the planned speeds as :meth:`speed_bounds` says."""
        return self._bounds_for(self.speed_bounds(fixed_speed, no_retreat, speed_now))

    def _bounds_for(self, speeds: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`bounds` for speed bounds already computed."""
        if speeds is None:
            return self._lbw, self._ubw
        lbw, ubw = self._lbw.copy(), self._ubw.copy()
        lbw[self._u_at[:, 0]], ubw[self._u_at[:, 0]] = speeds
        return lbw, ubw

    def solve(self, x0: np.ndarray, u_prev: np.ndarray, ref: np.ndarray, uref: np.ndarray,
              obstacles: np.ndarray = np.zeros((0, 3)), fixed_speed: float | None = None,
              no_retreat: int = 0) -> SolveResult:
        speeds = self.speed_bounds(fixed_speed, no_retreat, float(u_prev[0]))
        lbw, ubw = self._bounds_for(speeds)
        if fixed_speed is not None:
            u_prev = np.array([lbw[self._u_at[0, 0]], u_prev[1]])   # no speed change to limit
        p = self.pack_params(x0, u_prev, ref, uref, obstacles, speeds)
        if self._warm is None:
            w0 = self.initial_guess(x0, u_prev, uref, obstacles, speeds)
            lam_x0 = np.zeros(self._n_w)
            lam_g0 = np.zeros(len(self._lbg))
        else:
            w0, lam_x0, lam_g0 = self._warm["w"], self._warm["lam_x"], self._warm["lam_g"]
            if self._idx["x"]:
                w0 = w0.copy()
                # a measured yaw wrapped to (-pi, pi] (a pose topic) against a plan that went on past
                # pi: move the plan by whole turns, or the first gap is 2 pi (fatal for an RTI step)
                turns = round((float(x0[2]) - w0[self._yaw_idx[0]]) / (2 * math.pi))
                if turns:
                    w0[self._yaw_idx] += 2 * math.pi * turns
                a, b = self._idx["x"][0]
                w0[a:b] = np.concatenate([x0, u_prev])
        t0 = time.perf_counter()
        w, lam_x, lam_g, cost, status, ok, iterations = self._iterate(w0, p, lam_x0, lam_g0, t0, lbw, ubw)
        elapsed = time.perf_counter() - t0
        if elapsed > self.settings.max_cpu_time:
            ok, status = False, f"late ({status})"
        u = w[self._u_at]
        x = w[self._x_at] if self._x_at is not None else np.asarray(self._traj(w, p)).T
        slack = float(np.max(w[self._s_at])) if len(self._s_at) else 0.0
        finite = np.all(np.isfinite(w))
        if ok and finite:
            self._warm = {"w": self._shift(w), "lam_x": lam_x, "lam_g": lam_g}
            self.remember_plan(x)
        elif self.keep_warm_on_failure and self._warm is not None:
            self._warm["w"] = self._shift(self._warm["w"])
            self.remember_plan(self._predicted)
        else:
            self._warm = None
            self.remember_plan(None)
        return SolveResult(success=bool(ok and finite), status=status, u=u, x=x, solve_time_s=elapsed,
                           iterations=iterations, cost=cost, max_slack=slack)

    def pack_params(self, x0: np.ndarray, u_prev: np.ndarray, ref: np.ndarray, uref: np.ndarray,
                    obstacles: np.ndarray, speeds: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Parameter vector. ``ref`` (N+1, 4), ``uref`` (N, 2), ``obstacles`` (K, 3) rows ``x, y, radius``
        or (K, 5) rows ``x, y, radius, vx, vy`` (see :mod:`tt_common.movers`)."""
        N = self.N
        rows = self.obstacle_rows(x0, u_prev, uref, obstacles, speeds)     # (N+1, 3, K)
        return np.concatenate([np.asarray(x0, float), np.asarray(u_prev, float),
                               np.asarray(ref, float).reshape(N + 1, self.nx).ravel(),   # column-major of (nx, N+1)
                               np.asarray(uref, float).reshape(N, NU).ravel(),
                               rows.transpose(0, 2, 1).ravel()])                  # column-major of (3K, N+1)

    def initial_guess(self, x0: np.ndarray, u_prev: np.ndarray, uref: np.ndarray, obstacles: np.ndarray,
                      speeds: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Cold start: the variables of the :meth:`ControlBackend.cold_start` plan."""
        states, inputs = self.cold_start(x0, u_prev, uref, obstacles, speeds)
        w0 = np.zeros(self._n_w)
        w0[self._u_at] = inputs
        if self._x_at is not None:
            before = np.vstack([np.asarray(u_prev, float), inputs])      # z_k = (x_k, u_{k-1})
            for k, (a, b) in enumerate(self._idx["x"]):
                w0[a:b] = np.concatenate([states[k], before[k]])
        return w0

    def _gather_indices(self) -> None:
        """Index arrays that read the inputs, slacks and (multiple shooting) states out of the
        variables, and shift them a stage, in one numpy take each instead of a loop of slices."""
        n = self._w.shape[0]
        self._u_at = np.array([np.arange(a, b) for a, b in self._idx["u"]], dtype=int).reshape(-1, NU)
        self._s_at = np.concatenate([np.arange(a, b) for a, b in self._idx["s"]] or [np.zeros(0)]).astype(int)
        self._x_at = (np.array([np.arange(a, a + self.nx) for a, _ in self._idx["x"]], dtype=int)
                      if self.settings.shooting == "multiple" else None)
        shift = np.arange(n)
        for kind in ("x", "u", "s"):
            idx = self._idx[kind]
            for (a, b), (c, d) in zip(idx[:-1], idx[1:]):
                shift[a:b] = np.arange(c, d)
        self._shift_at = shift

    def _shift(self, w: np.ndarray) -> np.ndarray:
        """Shift a solution ahead by one control period, repeating the last stage: one stage when the
        period is ``dt``, else the fraction ``period / dt`` of one, linearly interpolated."""
        shifted = w[self._shift_at]
        fraction = self.settings.period / self.settings.dt
        if fraction >= 1.0 - 1e-12:
            return shifted
        return w + fraction * (shifted - w)


class NlpsolBackend(CasadiOcp):
    """A backend that solves the NLP with one CasADi ``nlpsol`` call per control step."""

    plugin = ""
    """The ``nlpsol`` plugin."""

    def _options(self) -> dict:
        """The plugin's options."""
        return {}

    def _accepted(self, status: str) -> bool:
        """Whether a solve that CasADi does not call a success is used all the same."""
        return status == "Solved_To_Acceptable_Level"

    def _make_solver(self, nlp: dict) -> ca.Function:
        opts = {"expand": True, "print_time": False, "error_on_fail": False, **self._options()}
        return ca.nlpsol("nmpc", self.plugin, nlp, opts)

    def _iterate(self, w, p, lam_x, lam_g, t0, lbw, ubw):
        sol = self._solver(x0=w, p=p, lbx=lbw, ubx=ubw, lbg=self._lbg, ubg=self._ubg, lam_x0=lam_x, lam_g0=lam_g)
        stats = self._solver.stats()
        status = stats.get("return_status", "unknown")
        status = f"{self.name}:{status}" if isinstance(status, int) else str(status)
        ok = bool(stats.get("success", False)) or self._accepted(status)
        return (np.asarray(sol["x"]).ravel(), np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel(),
                float(sol["f"]), status, ok, int(stats.get("iter_count", -1)))


class IpoptBackend(NlpsolBackend):
    """IPOPT (interior point, MUMPS), solved to convergence each step: the paper's solver."""

    name = plugin = "ipopt"

    def _options(self) -> dict:
        s = self.settings
        return {"ipopt": {"print_level": 0, "sb": "yes", "max_iter": s.max_iter, "max_cpu_time": s.max_cpu_time,
                          "tol": 1e-6, "acceptable_tol": 1e-4, "acceptable_iter": 5,
                          "warm_start_init_point": "yes", "mu_strategy": "adaptive", "linear_solver": "mumps"}}


class FatropBackend(NlpsolBackend):
    """fatrop: an interior point that detects the OCP's stage structure (multiple shooting only)."""

    name = plugin = "fatrop"

    def _options(self) -> dict:
        return {"structure_detection": "auto", "equality": [bool(lo == hi) for lo, hi in zip(self._lbg, self._ubg)],
                "fatrop": {"print_level": 0, "max_iter": self.settings.max_iter, "tol": 1e-6}}


class SqpBackend(NlpsolBackend):
    """CasADi's sqpmethod with the qrqp active-set QP solver and the exact Hessian, to convergence."""

    name, plugin = "sqp", "sqpmethod"

    def _max_iter(self) -> int:
        return self.settings.max_iter

    def _options(self) -> dict:
        return {"qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
                "max_iter": self._max_iter(), "print_header": False, "print_iteration": False,
                "print_status": False, "tol_pr": 1e-6, "tol_du": 1e-4, "hessian_approximation": "exact",
                "convexify_strategy": "regularize", "convexify_margin": 1e-6}


class SqpRtiBackend(SqpBackend):
    """sqpmethod stopped after one exact-Hessian QP per control step (multiple shooting only)."""

    name = "sqp_rti"

    def _max_iter(self) -> int:
        return 1

    def _accepted(self, status: str) -> bool:
        return status == "Maximum_Iterations_Exceeded" or super()._accepted(status)   # one QP is the scheme
