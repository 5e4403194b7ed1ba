"""Gauss-Newton real-time iterations: one to ``rti_max_qps`` warm-started QPs per control step, each
one call of a single CasADi function (linearisation and QP together).

:class:`RtiMultipleShooting` has a constant Hessian (the cost is quadratic in the variables) and a
sparse QP (hpipm by default, stage-structured); :class:`RtiSingleShooting` forms the Gauss-Newton
Hessian 2 J^T J of the cost's residuals at every step, a dense condensed QP (qpOASES by default).
"""

from __future__ import annotations

import abc
import threading
import time
from typing import Any

import casadi as ca
import numpy as np

from nmpc_planner.casadi_ocp import CasadiOcp
from nmpc_planner.ocp import NmpcSettings
from tt_common.errors import ConfigError
from tt_common.vehicle import VehicleParams

RTI_QP_INFEASIBILITY = 0.02  # a QP step violating its linearised constraints by more has failed [m, rad];
# seen: failed QPs 0.19-7.3, steps of a not quite converged hpipm 1e-4-5e-3 (usable, the next QP corrects)
QRQP_MAX_ITER = 1000  # active-set changes of one qrqp QP (a warm one takes 1-20, a cold one a few hundred)


def bind_buffer(fn: ca.Function) -> tuple[list[np.ndarray], list[np.ndarray], Any, Any]:
    """``(inputs, outputs, evaluate, buffer)``: arrays for the nonzeros of each of ``fn``'s inputs and
    outputs, bound to its buffer: fill the inputs, call ``evaluate()``, read the outputs
    (``buffer.ret()``: the evaluation's return code). Keep ``buffer`` as long as ``evaluate``: it
    holds the memory that ``evaluate`` runs in (dropping it crashed the interpreter)."""
    inputs = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
    outputs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
    buffer, evaluate = fn.buffer()
    for i, a in enumerate(inputs):
        buffer.set_arg(i, memoryview(a))
    for i, o in enumerate(outputs):
        buffer.set_res(i, memoryview(o))
    return inputs, outputs, evaluate, buffer


class BufferedFunction:
    """A CasADi Function with dense inputs and outputs called through its buffer (:func:`bind_buffer`):
    the arguments are copied into preallocated arrays and the results come out of others, with none
    of the DM conversions of a plain call (0.3-0.4 ms less per ``rti`` step call at N = 60:
    ``tt-bench-step``). One call at a time (a lock); the results are copies. A Function with a sparse
    input or output is called the plain way."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        dense = all(fn.sparsity_in(i).is_dense() for i in range(fn.n_in())) and \
            all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out()))
        self._eval = None
        if dense:
            self._args, self._outs, self._eval, self._buffer = bind_buffer(fn)
        self._lock = threading.Lock()

    def __call__(self, *args) -> list[np.ndarray]:
        if self._eval is None:
            return [np.asarray(v).ravel() for v in self.fn.call([ca.DM(np.ravel(a)) for a in args])]
        with self._lock:
            for dst, src in zip(self._args, args):
                dst[:] = np.ravel(src)
            self._eval()
            if self._buffer.ret():      # a failed evaluation: no results (NaN) rather than the last call's
                return [np.full_like(o, np.nan) for o in self._outs]
            return [o.copy() for o in self._outs]




class RtiBackend(CasadiOcp):
    """``solver: rti``: the step function (w, p, lam_x, lam_g, lbw, ubw) -> (w + dw, lam_x+, lam_g+,
    f(w), infeasibility, max |dw|). The constraints are linearised at ``w``; the QP is warm-started from
    the previous multipliers; ``infeasibility`` is the largest violation of the linearised constraints by
    ``dw`` (a failed QP shows there). A subclass gives the linearisation and the Hessian."""

    name = "rti"
    keep_warm_on_failure = True
    default_qp = ""
    """The QP solver of ``rti_qp: auto``."""

    def __init__(self, settings: NmpcSettings, vehicle: VehicleParams):
        qp = settings.rti_qp
        self.qp_solver = qp if qp != "auto" else self.default_qp
        self.codegen_note = ""
        """How the step function runs when ``codegen`` is set: compiled, or why not."""
        super().__init__(settings, vehicle)

    @property
    def terminal_in_last_stage(self) -> bool:
        return self.qp_solver == "hpipm"

    @abc.abstractmethod
    def _linearisation(self, nlp: dict) -> tuple[ca.Function, ca.DM | None]:
        """``(lin, H)``: ``lin(w, p) -> (grad f, g, dg/dw, f, ...)`` and the constant Hessian, or None
        when :meth:`_hessian` forms it from ``lin``'s outputs at each call."""

    def _hessian(self, outs: list) -> ca.MX:
        """The Hessian from the linearisation's outputs (when it is not constant)."""
        raise NotImplementedError

    def _qp_pattern(self, lin: ca.Function, n: int) -> ca.DM:
        """The sparsity pattern of a Hessian formed at each call."""
        raise NotImplementedError

    def _make_solver(self, nlp: dict) -> ca.Function:
        w, p, g = nlp["x"], nlp["p"], nlp["g"]
        n = w.shape[0]
        lin, H = self._linearisation(nlp)
        W, P = ca.MX.sym("w", n), ca.MX.sym("p", p.shape[0])
        LX, LG = ca.MX.sym("lam_x", n), ca.MX.sym("lam_g", g.shape[0])
        LBW, UBW = ca.MX.sym("lbw", n), ca.MX.sym("ubw", n)       # variable bounds, per call (a fixed speed)
        outs = lin(W, P)
        grad, gv, jac, fv = outs[:4]
        lbg, ubg = ca.DM(self._lbg), ca.DM(self._ubg)
        name = self.qp_solver
        cap = self.settings.rti_qp_max_iter or None
        if H is None:
            qp = self.rti_qp(name, self._qp_pattern(lin, n), lin.sparsity_out(2), cap)
            H = self._hessian(outs)
        else:
            qp = self.rti_qp(name, H, lin.sparsity_out(2), cap)
        sol = qp(h=H, g=grad, a=jac, lba=lbg - gv, uba=ubg - gv, lbx=LBW - W, ubx=UBW - W, lam_x0=LX, lam_a0=LG)
        dw = sol["x"]
        g_lin = gv + ca.mtimes(jac, dw)
        infeasibility = ca.mmax(ca.vertcat(ca.fmax(lbg - g_lin, 0), ca.fmax(g_lin - ubg, 0)))
        step = ca.Function(f"rti_step_{name}", [W, P, LX, LG, LBW, UBW],
                           [W + dw, sol["lam_x"], sol["lam_a"], fv, infeasibility, ca.mmax(ca.fabs(dw))],
                           ["w", "p", "lam_x", "lam_g", "lbw", "ubw"],
                           ["w_next", "lam_x_next", "lam_g_next", "f", "infeasibility", "step"])
        self.rti_parts = {"lin": lin, "qp": qp, "H": H if isinstance(H, ca.DM) else None}
        """The step's two parts on their own (linearisation, QP), for ``tt-bench``'s breakdown of a step."""
        if self.settings.codegen and name == "qrqp":
            from nmpc_planner.codegen import compiled
            step, self.codegen_note = compiled(step)
        elif self.settings.codegen:
            self.codegen_note = "codegen: not for the hpipm QP (it links hpipm/blasfeo), using the CasADi virtual machine"
        self._step = BufferedFunction(step)
        return step

    @staticmethod
    def rti_qp(name: str, H: ca.DM, a_sparsity: ca.Sparsity, iter_max: int | None = None) -> ca.Function:
        """qrqp (sparse active set: one factorisation per step when warm), hpipm (Riccati interior
        point; the stage structure is detected from the order of variables and constraints), qpOASES
        or daqp (dense active set). ``iter_max`` caps hpipm's iterations (``tt-bench-step`` times it
        so: its cost per iteration)."""
        if name == "hpipm":
            cap = {} if iter_max is None else {"iter_max": int(iter_max)}
            return ca.conic("rti_qp_hpipm", "hpipm", {"h": H.sparsity(), "a": a_sparsity},
                            {"error_on_fail": False, "hpipm": {"mode": "speed_abs", "warm_start": 1, **cap}})
        if name == "qpoases":
            return ca.conic("rti_qp_qpoases", "qpoases", {"h": H.sparsity(), "a": a_sparsity},
                            {"error_on_fail": False, "printLevel": "none", "sparse": False})
        if name == "daqp":
            return ca.conic("rti_qp_daqp", "daqp", {"h": H.sparsity(), "a": a_sparsity}, {"error_on_fail": False})
        return ca.conic("rti_qp_qrqp", "qrqp", {"h": H.sparsity(), "a": a_sparsity},
                        {"print_iter": False, "print_header": False, "error_on_fail": False, "max_iter": QRQP_MAX_ITER})

    def _iterate(self, w, p, lam_x, lam_g, t0, lbw, ubw):
        """Up to ``rti_max_qps`` Gauss-Newton steps; the next is skipped once the step is below
        ``rti_tolerance`` or when it would not fit in ``max_cpu_time``. A failed first QP fails the
        solve; a failed later one leaves the iterate before it."""
        s = self.settings
        cost, qps, status, ok = float("nan"), 0, "rti:no_step", False
        while qps < s.rti_max_qps:
            out = self._step(w, p, lam_x, lam_g, lbw, ubw)
            qps += 1
            w_next, infeasible, step = out[0], float(out[4][0]), float(out[5][0])
            if not (np.all(np.isfinite(w_next)) and infeasible <= RTI_QP_INFEASIBILITY and step < 1e3):
                if not ok:
                    status = f"rti:qp_failed ({self.qp_solver}, infeasibility {infeasible:.2g})"
                break
            w, lam_x, lam_g, cost, ok = w_next, out[1], out[2], float(out[3][0]), True
            status = f"rti:{'converged' if step < s.rti_tolerance else 'step'} ({self.qp_solver})"
            spent = time.perf_counter() - t0
            if step < s.rti_tolerance or spent * (qps + 1) / qps > s.max_cpu_time:
                break
        return w, lam_x, lam_g, cost, status, ok, qps


class RtiMultipleShooting(RtiBackend):
    """``rti`` in multiple shooting: the cost is quadratic in the variables, so its Hessian is constant
    (the Gauss-Newton Hessian: the constraints' curvature is left out, which keeps the QP convex)."""

    default_qp = "hpipm"

    def _linearisation(self, nlp):
        w, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        hess = ca.hessian(f, w)[0]
        if ca.depends_on(hess, ca.vertcat(w, p)):
            raise ConfigError("planner.solver: rti needs a cost quadratic in the variables (multiple shooting)")
        H = ca.DM(ca.evalf(hess)) + 1e-8 * ca.DM.eye(w.shape[0])    # the tiny diagonal keeps zero weights solvable
        return ca.Function("rti_lin", [w, p], [ca.gradient(f, w), g, ca.jacobian(g, w), f]), H


class RtiSingleShooting(RtiBackend):
    """``rti`` in single shooting: the states are functions of the inputs and the cost is not quadratic
    in the variables; the Gauss-Newton Hessian 2 J^T J of the residuals (cost = |resid|^2 + lin_cost),
    formed numerically at each call (symbolically it is huge)."""

    default_qp = "qpoases"

    def _linearisation(self, nlp):
        w, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        return ca.Function("rti_lin", [w, p], [ca.gradient(f, w), g, ca.jacobian(g, w), f,
                                               ca.jacobian(self._resid, w)]), None

    def _qp_pattern(self, lin, n):
        ones = ca.DM(lin.sparsity_out(4), 1.0)
        return ca.mtimes(ones.T, ones) + ca.DM.eye(n)

    def _hessian(self, outs):
        return 2 * ca.mtimes(outs[4].T, outs[4]) + 1e-8 * ca.DM.eye(outs[4].shape[1])
