"""``tt-bench``: the solver backends side by side, in one run, on the same machine.

Closed-loop runs (headless plant) of the four paper scenarios (circles forward and backward,
obstacle missions forward and backward) and of the circles from the paper's start, with each
backend: per-step solve time median / p95 / p99 / max, solver failures, tracking error and
success. A backend is a solver name, or ``rti/qrqp`` / ``rti/hpipm`` for the real-time iteration
with a given QP solver (plain ``rti`` picks one itself), with ``+stage<K>`` for ``stage_obstacles: K``
(e.g. ``acados+stage2``). Then solve time versus horizon N for IPOPT and the RTI variants (a PNG).
``make bench`` writes them to docs/results/bench.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from evaluation.closed_loop import run_closed_loop
from nmpc_planner.backend import make_solver
from nmpc_planner.model import make_plant
from nmpc_planner.ocp import SOLVERS
from nmpc_planner.rti import RtiBackend, bind_buffer
from nmpc_planner.planner import LocalPlanner
from evaluation.scenario import load_scenario
from tt_common.resources import package_share

SCENARIOS = ("forward_circle", "backward_circle", "forward_obstacles", "backward_obstacles",
             "forward_circle_paper_start", "backward_circle_paper_start")
BACKENDS = ("ipopt", "fatrop", "sqp", "sqp_rti", "rti/qrqp", "rti/hpipm", "acados", "rti/hpipm+stage2",
            "acados+stage2")
CHOICES = tuple(SOLVERS) + ("rti/qrqp", "rti/hpipm", "rti/hpipm+stage2", "acados+stage2")
SAME_ACCURACY_M = 0.005
"""A backend's closed loop is as accurate as IPOPT's when its path error (max) and final error are
each within this of IPOPT's on every scenario."""
HORIZONS = (20, 40, 60, 100, 200)


def configured(settings, backend: str):
    """``settings`` with the backend ``solver``, ``solver/qp`` and ``+stage<K>`` applied (K at most the
    scenario's slots: without obstacle slots ``+stage<K>`` is the plain backend)."""
    backend, _, stage = backend.partition("+stage")
    solver, _, qp = backend.partition("/")
    return dataclasses.replace(settings, solver=solver, **({"rti_qp": qp} if qp else {}),
                               **({"stage_obstacles": min(int(stage), settings.max_obstacles)} if stage else {}))


def accuracy_lines(rows: list[dict]) -> list[str]:
    """Per backend: whether its path and final errors are within :data:`SAME_ACCURACY_M` of IPOPT's on
    every scenario both completed, and its median solve time against rti/hpipm's, scenario by scenario."""
    by = {(r["scenario"], r["solver"]): r for r in rows}
    lines = []
    for solver in dict.fromkeys(r["solver"] for r in rows):
        if solver == "ipopt":
            continue
        worst, ratios, missed = 0.0, [], []
        for (name, other), r in by.items():
            base, fast = by.get((name, "ipopt")), by.get((name, "rti/hpipm"))
            if other != solver or base is None:
                continue
            if not (r["success"] and base["success"]):
                missed.append(name)
                continue
            for key in ("path_max_error_m", "final_position_error_m"):
                if r[key] is not None and base[key] is not None:
                    worst = max(worst, abs(r[key] - base[key]))
            if fast is not None and solver != "rti/hpipm" and r["solve_time_ms"]["median"]:
                ratios.append(fast["solve_time_ms"]["median"] / r["solve_time_ms"]["median"])
        same = "as accurate as IPOPT" if worst <= SAME_ACCURACY_M and not missed else "not as accurate as IPOPT"
        speed = (f"; median solve {min(ratios):.2f}-{max(ratios):.2f}x the speed of rti/hpipm" if ratios else "")
        fails = f"; failed {', '.join(missed)}" if missed else ""
        lines.append(f"- {solver}: {same} (largest path or final difference {100 * worst:.2f} cm){speed}{fails}")
    return lines


def closed_loop_rows(solvers: Sequence[str], scenarios: Sequence[str], progress=None) -> list[dict]:
    rows = []
    for name in scenarios:
        for solver in solvers:
            sc = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
            sc.settings = configured(sc.settings, solver)
            t0 = time.perf_counter()
            metrics, log = run_closed_loop(sc)
            rows.append({"scenario": name, "solver": solver, "success": metrics["success"],
                         "qp_iterations": float(np.median(log.iterations)) if log.iterations else None,
                         "path_max_error_m": metrics["path_max_error_m"],
                         "final_position_error_m": metrics["final_position_error_m"],
                         "min_clearance_m": metrics["min_clearance_m"], "solver_failures": metrics["solver_failures"],
                         "steps": metrics["steps"], "solve_time_ms": metrics["solve_time_ms"],
                         "wall_s": time.perf_counter() - t0})
            st = metrics["solve_time_ms"]
            line = (f"{name:30s} {solver:8s} success={metrics['success']} median={st['median']:.2f} ms "
                    f"p99={st['p99']:.2f} ms")
            if progress is None:
                print(line, flush=True)
            else:
                progress.write(line)
                progress.update(progress.done + 1)
    return rows


def horizon_rows(solvers: Sequence[str], steps: int = 60, progress=None) -> list[dict]:
    """Median solve time over ``steps`` closed-loop steps of forward_circle for each N."""
    rows = []
    for solver in solvers:
        for n in HORIZONS:
            sc = load_scenario(package_share("config", "scenarios", "forward_circle.yaml"))
            sc.settings = dataclasses.replace(configured(sc.settings, solver), horizon=n)
            planner = LocalPlanner(sc.vehicle, sc.settings, sc.mission, sc.start, make_solver(sc.settings, sc.vehicle))
            plant = make_plant(sc.vehicle, sc.settings.dt)
            x = sc.start.copy()
            times = []
            for _ in range(steps):
                out = planner.step(x)
                times.append(out.result.solve_time_s)
                x = plant(x, out.u)
            rows.append({"solver": solver, "horizon": n, "median_ms": 1e3 * float(np.median(times[5:])),
                         "p95_ms": 1e3 * float(np.percentile(times[5:], 95))})
            line = f"N={n:4d} {solver:8s} median={rows[-1]['median_ms']:.2f} ms"
            if progress is None:
                print(line, flush=True)
            else:
                progress.write(line)
                progress.update(progress.done + 1)
    return rows


BREAKDOWN = ("forward_circle", "forward_obstacles")
ITERATION_CAPS = (1, 3)
"""hpipm's iteration caps the breakdown times the QP at too: its fixed cost and its cost per iteration."""


class _Timed:
    """Calls ``f`` and keeps ``(seconds, args)`` of every call."""

    def __init__(self, f):
        self.f, self.calls = f, []

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = self.f(*args, **kwargs)
        self.calls.append((time.perf_counter() - t0, args))
        return out


class _Nonzeros:
    """Calls ``fn`` through its buffer on the nonzeros of its inputs, given by name, as the solver
    calls its step function: the parts of a step timed without DM conversions."""

    def __init__(self, fn):
        self.fn = fn
        inputs, self.outs, self._eval, self._buffer = bind_buffer(fn)
        self.args = dict(zip(fn.name_in(), inputs))

    def __call__(self, **nonzeros) -> list[np.ndarray]:
        for k, v in nonzeros.items():
            self.args[k][:] = v
        self._eval()
        return self.outs


def step_breakdown(name: str, steps: int = 300) -> dict:
    """Where one ``rti`` control step's time goes, over ``steps`` closed-loop steps of ``name`` (its
    default horizon): the whole ``LocalPlanner.step``, the solver's ``solve``, its CasADi step calls,
    the first of them again as a plain call, the parameter packing, and the linearisation and the QP
    of the step's first call timed again on their own with the same inputs, each through its buffer
    as the step function is called (multiple shooting: a constant Hessian)."""
    import casadi as ca
    sc = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
    sc.settings = dataclasses.replace(sc.settings, solver="rti")
    solver = make_solver(sc.settings, sc.vehicle)
    if solver.rti_parts["H"] is None:
        raise ValueError(f"{name}: the step breakdown needs multiple shooting (a constant QP Hessian)")
    planner = LocalPlanner(sc.vehicle, sc.settings, sc.mission, sc.start, solver)
    plant = make_plant(sc.vehicle, sc.settings.dt)
    solver._step = calls = _Timed(solver._step)
    solver.solve = solve = _Timed(solver.solve)
    solver.pack_params = pack = _Timed(solver.pack_params)
    lin, qp = _Nonzeros(solver.rti_parts["lin"]), _Nonzeros(solver.rti_parts["qp"])
    capped = {}
    if solver.qp_solver == "hpipm":
        capped = {k: _Nonzeros(RtiBackend.rti_qp("hpipm", solver.rti_parts["H"], solver.rti_parts["lin"].sparsity_out(2),
                                                    iter_max=k)) for k in ITERATION_CAPS}
    for f in (qp, *capped.values()):
        f.args["h"][:] = solver.rti_parts["H"].nonzeros()
    lbg, ubg = solver._lbg, solver._ubg
    rec = {k: [] for k in ("step", "solve", "calls", "plain", "pack", "lin", "qp_time", "qps", "qp_iters",
                           *(f"qp_cap{k}" for k in capped))}
    cap_iters = {k: [] for k in capped}
    x = sc.start.copy()
    for _ in range(steps):
        n_calls = len(calls.calls)
        t0 = time.perf_counter()
        out = planner.step(x)
        rec["step"].append(time.perf_counter() - t0)
        rec["solve"].append(solve.calls[-1][0])
        rec["pack"].append(pack.calls[-1][0])
        mine = calls.calls[n_calls:]
        rec["calls"].append(sum(c[0] for c in mine))
        rec["qps"].append(len(mine))
        w, p, lam_x, lam_g, lbw, ubw = mine[0][1]
        t0 = time.perf_counter()
        calls.f.fn(w, p, lam_x, lam_g, lbw, ubw)         # the same call the plain way: DM conversions
        rec["plain"].append(time.perf_counter() - t0)
        t1 = time.perf_counter()
        grad, gv, jac = (v.copy() for v in lin(i0=w, i1=p)[:3])
        t2 = time.perf_counter()
        inputs = {"g": grad, "a": jac, "lba": lbg - gv, "uba": ubg - gv, "lbx": lbw - w, "ubx": ubw - w,
                  "lam_x0": lam_x, "lam_a0": lam_g}
        t3 = time.perf_counter()
        qp(**inputs)
        t4 = time.perf_counter()
        rec["lin"].append(t2 - t1)
        rec["qp_time"].append(t4 - t3)
        for k, f in capped.items():
            t5 = time.perf_counter()
            f(**inputs)
            rec[f"qp_cap{k}"].append(time.perf_counter() - t5)
        # the iteration counts from plain calls with the same inputs (untimed; a buffered call keeps no stats)
        plain = {**{k: v for k, v in inputs.items() if k != "a"}, "h": solver.rti_parts["H"],
                 "a": ca.DM(solver.rti_parts["lin"].sparsity_out(2), jac)}
        for f, counts in ((qp, rec["qp_iters"]), *((f, cap_iters[k]) for k, f in capped.items())):
            f.fn(**plain)
            counts.append(f.fn.stats().get("iter_count", -1))
        x = plant(x, out.u)
        if planner.after_move(x)[0]:
            break
    stats = {k: (1e3 * float(np.median(v[5:])), 1e3 * float(np.percentile(v[5:], 95))) for k, v in rec.items()
             if k not in ("qps", "qp_iters")}
    row = {"scenario": name, "horizon": sc.settings.horizon, "obstacle_slots": solver.M, "qp": solver.qp_solver,
           "steps": len(rec["step"]), "qps_per_step": float(np.mean(rec["qps"])),
           "qp_iterations": float(np.median(rec["qp_iters"][5:])), **stats}
    if capped:   # the QP's time as fixed + iterations x per iteration, from the medians at the two caps
        row["qp_cap_iterations"] = {k: max(v) for k, v in cap_iters.items()}
        (k0, k1), (t0, t1) = ITERATION_CAPS, (stats[f"qp_cap{k}"][0] for k in ITERATION_CAPS)
        row["qp_per_iteration"] = (t1 - t0) / (k1 - k0)
        row["qp_fixed"] = t0 - k0 * row["qp_per_iteration"]
    return row


def breakdown_table(rows: list[dict]) -> str:
    lines = ["| scenario | N / obstacle slots / QP | QPs per step | planner step | solver solve | CasADi step calls | "
             "one call, plain | of one call: linearisation | of one call: QP | QP iterations | QP capped at "
             f"{' / '.join(map(str, ITERATION_CAPS))} iterations | QP fixed + per iteration | parameter packing | "
             "Python outside the calls |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cell = lambda k: f"{r[k][0]:.3f} / {r[k][1]:.3f}"   # noqa: E731
        rest = r["step"][0] - r["calls"][0]
        caps = (" / ".join(f"{r[f'qp_cap{k}'][0]:.3f}" for k in ITERATION_CAPS) if "qp_fixed" in r else "-")
        split = f"{r['qp_fixed']:.3f} + {r['qp_per_iteration']:.3f}" if "qp_fixed" in r else "-"
        lines.append(f"| {r['scenario']} | {r['horizon']} / {r['obstacle_slots']} / {r['qp']} | {r['qps_per_step']:.2f} | "
                     f"{cell('step')} | {cell('solve')} | {cell('calls')} | {cell('plain')} | {cell('lin')} | {cell('qp_time')} | "
                     f"{r['qp_iterations']:g} | {caps} | {split} | {cell('pack')} | {rest:.3f} |")
    return "\n".join(lines)


def breakdown_main(argv: Sequence[str] | None = None) -> int:
    """``tt-bench-step``: the breakdown of an ``rti`` control step (docs/results/step.md)."""
    parser = argparse.ArgumentParser(prog="tt-bench-step", description=breakdown_main.__doc__)
    parser.add_argument("--steps", type=int, default=300, help="closed-loop steps per scenario")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/step.md (make: docs/results)")
    args = parser.parse_args(argv)
    rows = [step_breakdown(name, args.steps) for name in BREAKDOWN]
    text = breakdown_table(rows)
    print(text)
    if args.report:
        from evaluation.reports import write_report
        r0, r1 = rows
        head = (f"rti step at N = 60: {r0['step'][0]:.2f} / {r1['step'][0]:.2f} ms (0 / {r1['obstacle_slots']} "
                f"obstacles); QP {100 * r0['qp_time'][0] / r0['step'][0]:.0f} / "
                f"{100 * r1['qp_time'][0] / r1['step'][0]:.0f} % (hpipm {r0['qp_per_iteration']:.2f} / "
                f"{r1['qp_per_iteration']:.2f} ms an iteration), Python outside CasADi "
                f"{100 * (1 - r0['calls'][0] / r0['step'][0]):.0f} / {100 * (1 - r1['calls'][0] / r1['step'][0]):.0f} %")
        write_report("step", "An rti control step, broken down", "make bench", head,
                     f"Median / p95 [ms] over {args.steps} closed-loop steps of each mission (the first 5 left out), one run. "
                     "'QP iterations': the median count of the QP solver's iterations in that timed QP. "
                     "'QP capped at' is the same QP again with hpipm's iterations capped (iter_max), and 'QP fixed + "
                     "per iteration' the line through those two medians: what the QP costs before its first iteration "
                     "and what each iteration adds. "
                     "'CasADi step calls' is the solver's fused step function (linearisation, QP and the step check "
                     "in one call) called through its buffer (preallocated arrays), summed over the step's QPs; "
                     "'one call, plain' is the first of them again as a plain CasADi call (its inputs and outputs "
                     "converted to and from DM); the linearisation and the QP are the first call's "
                     "two parts timed again on their own with the same inputs, each through its buffer. 'Python outside the calls' is the "
                     "planner step's median less the calls' median: the reference, the margins, the parameter "
                     "packing, the warm start and the unpacking of the result.\n\n" + text, Path(args.report))
    return 0


def table(rows: list[dict]) -> str:
    base = {r["scenario"]: r["solve_time_ms"]["median"] for r in rows if r["solver"] == "ipopt"}
    lines = ["| scenario | solver | success | path max / final [cm] | clearance [m] | solve median / p95 / p99 / max [ms] "
             "| speed-up vs IPOPT (median) | iterations (median) | failures |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        st = r["solve_time_ms"]
        speed = base.get(r["scenario"], float("nan")) / st["median"] if st["median"] else float("nan")
        path = "-" if r["path_max_error_m"] is None else f"{100 * r['path_max_error_m']:.1f}"
        clear = "-" if r["min_clearance_m"] is None else f"{r['min_clearance_m']:.2f}"
        lines.append(f"| {r['scenario']} | {r['solver']} | {'yes' if r['success'] else 'NO'} | "
                     f"{path} / {100 * r['final_position_error_m']:.1f} | {clear} | {st['median']:.2f} / {st['p95']:.2f} / "
                     f"{st['p99']:.2f} / {st['max']:.1f} | {speed:.1f}x | "
                     f"{'-' if r.get('qp_iterations') is None else format(r['qp_iterations'], 'g')} | {r['solver_failures']} |")
    return "\n".join(lines)


def horizon_plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    for solver in sorted({r["solver"] for r in rows}):
        pts = [(r["horizon"], r["median_ms"]) for r in rows if r["solver"] == solver]
        ax.plot(*zip(*pts), "o-", label=solver)
    ax.set_xlabel("horizon N")
    ax.set_ylabel("median solve time [ms]")
    ax.set_title("forward_circle, closed loop: solve time vs horizon")
    ax.grid(alpha=0.3)
    ax.legend()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-bench", description=__doc__.splitlines()[0])
    parser.add_argument("--solvers", nargs="+", default=list(BACKENDS), choices=CHOICES)
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    parser.add_argument("--plot", default="docs/solve_time_vs_horizon.png")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/bench.md (make: docs/results)")
    args = parser.parse_args(argv)
    from evaluation.progress import Progress

    # the runs, one after the other in this process (timings side by side): the closed loops, then
    # the horizon sweep of two backends
    progress = Progress(len(args.solvers) * len(args.scenarios) + 2 * len(HORIZONS), "tt-bench", unit=" runs")
    rows = closed_loop_rows(args.solvers, args.scenarios, progress)
    medians = {}
    for r in rows:
        medians.setdefault(r["solver"], []).append(r["solve_time_ms"]["median"])
    # the fastest backend that completes every scenario (one that fails a mission is no candidate)
    complete = {r["solver"] for r in rows} - {r["solver"] for r in rows if not r["success"]}
    fastest = min(complete or medians, key=lambda k: float(np.median(medians[k])))
    swept = sorted({"ipopt", fastest} | ({"rti/qrqp", "rti/hpipm"} & set(medians)))
    progress.total = progress.done + len(swept) * len(HORIZONS)
    hrows = horizon_rows(swept, progress=progress)
    progress.close()
    horizon_plot(hrows, Path(args.plot))
    text = table(rows)
    htext = ["| N | " + " | ".join(sorted({r["solver"] for r in hrows})) + " |",
             "|---|" + "---|" * len({r["solver"] for r in hrows})]
    for n in HORIZONS:
        cells = [f"{r['median_ms']:.2f}" for r in sorted(hrows, key=lambda r: r["solver"]) if r["horizon"] == n]
        htext.append(f"| {n} | " + " | ".join(cells) + " |")
    full = (text + f"\n\nAgainst IPOPT's closed loop (within {100 * SAME_ACCURACY_M:g} cm of its path and final "
            "errors on every scenario) and rti/hpipm's solve time:\n\n" + "\n".join(accuracy_lines(rows))
            + "\n\nMedian solve time [ms] against the horizon (forward_circle, 60 closed-loop steps, "
            f"`{args.plot}`):\n\n" + "\n".join(htext))
    print(full)
    if args.report:
        from evaluation.reports import write_report
        ipopt = {r["scenario"]: r["solve_time_ms"]["median"] for r in rows if r["solver"] == "ipopt"}
        ratios = [ipopt[r["scenario"]] / r["solve_time_ms"]["median"] for r in rows
                  if r["solver"] == fastest and r["scenario"] in ipopt and r["solve_time_ms"]["median"]]
        best = [r["solve_time_ms"]["median"] for r in rows if r["solver"] == fastest]
        head = (f"{fastest}: median control solve {min(best):.2f}-{max(best):.2f} ms, "
                f"{min(ratios):.1f}-{max(ratios):.1f}x faster than IPOPT"
                if ratios else f"fastest backend: {fastest}")
        write_report("bench", "Solve speed of the backends", "make bench", head,
                     "The headless closed loop of each scenario with each backend, one after the other in one run "
                     "(medians, p95/p99 over the mission's control steps). A solve is the backend's solver calls: "
                     "for acados also its stage data written and the plan read back through its C functions; a "
                     "CasADi backend's parameter packing, 0.02-0.2 ms, is outside (results/step.md). "
                     "`+stage2`: `planner.stage_obstacles: 2`.\n\n" + full, Path(args.report))
    # a backend that fails is a measurement; the bench fails when IPOPT or the RTI variant that
    # `rti_qp: auto` picks (hpipm in multiple shooting) fails a paper scenario
    return 0 if all(r["success"] for r in rows if r["solver"] in ("ipopt", "rti/hpipm")) else 1


if __name__ == "__main__":
    sys.exit(main())
