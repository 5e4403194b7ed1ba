"""Command-line tools: ``tt-headless``, ``tt-paper`` and ``tt-bound``.

Exit status: 0 mission success, 1 mission failure, 2 bad input (one line on stderr
naming the file and the key, no traceback, no output folder left behind).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

from tt_common.errors import ConfigError
from nmpc_planner.ocp import SHOOTINGS, SOLVERS


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors also exit 2, in one line
        self.print_usage(sys.stderr)
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _fail_config(prog: str, exc: ConfigError) -> int:
    sys.stderr.write(f"{prog}: error: {exc}\n")
    return 2


def _load(path: str, shooting: str | None, solver: str | None, mode: str | None):
    from evaluation.scenario import load_scenario

    scenario = load_scenario(path)
    if shooting:
        scenario.settings.shooting = shooting
    if solver:
        scenario.settings.solver = solver
    if mode:
        scenario.settings.mode = mode
    scenario.settings.validate()
    if scenario.settings.solver == "acados":     # refused at once where it cannot be built or loaded
        from nmpc_planner.acados_backend import AcadosUnavailable, unavailable
        why = unavailable()
        if why:
            raise AcadosUnavailable(f"planner.solver: acados: {why}")
    return scenario


def _write_outputs(out: Path, metrics: dict, scenario, log, plots: bool = True) -> None:
    """Write metrics.json and the plots into a temporary sibling, then move it into place."""
    out = out.resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        (tmp / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
        if plots:
            from evaluation.plots import save_plots
            save_plots(scenario, log, tmp, route=log.route)
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


class _Progress:
    """One updating terminal line (or a line every 10 % when stderr is not a terminal)."""

    def __init__(self, name: str, max_time: float):
        self.name, self.max_time = name, max_time
        self.tty = sys.stderr.isatty()
        self.last_decile = -1
        self.t0 = time.perf_counter()

    def __call__(self, step: int, t: float, state, info: dict) -> None:
        decile = int(10 * t / self.max_time)
        if self.tty and step % 5 == 0:
            sys.stderr.write(f"\r{self.name}: t={t:6.1f}/{self.max_time:.0f} s  goal {info['pos_err']:7.3f} m  "
                             f"hitch {state[3]:+.3f}  solve {info['solve_ms']:6.1f} ms  ")
            sys.stderr.flush()
        elif not self.tty and decile != self.last_decile:
            self.last_decile = decile
            sys.stderr.write(f"{self.name}: t={t:.1f} s, {info['pos_err']:.2f} m to goal\n")

    def done(self) -> None:
        if self.tty:
            sys.stderr.write("\n")


def headless_main(argv: Sequence[str] | None = None) -> int:
    parser = _Parser(prog="tt-headless", description="Closed-loop NMPC mission on the kinematic plant.")
    parser.add_argument("scenario", help="scenario YAML file")
    parser.add_argument("--out", required=True, help="output folder for metrics.json and the PNG plots")
    parser.add_argument("--shooting", choices=SHOOTINGS, help="override planner.shooting")
    parser.add_argument("--solver", choices=SOLVERS, help="override planner.solver")
    parser.add_argument("--mode", choices=("preview", "lookahead"), help="override planner.mode (path following)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.add_argument("--no-plots", action="store_true", help="write metrics.json only, not the PNG plots")
    args = parser.parse_args(argv)
    try:
        scenario = _load(args.scenario, args.shooting, args.solver, args.mode)
        warnings = list(scenario.warnings)
        if scenario.path is not None:      # refused before the mission starts, and before anything is written
            from nmpc_planner.feasibility import InfeasibleMission, path_change_limits
            try:
                warnings += path_change_limits(scenario.vehicle, scenario.settings, scenario.path,
                                               scenario.direction_sign())
            except InfeasibleMission as exc:
                raise InfeasibleMission(f"{args.scenario}: {exc}") from None
    except ConfigError as exc:
        return _fail_config(parser.prog, exc)
    for warning in warnings:
        print(f"{parser.prog}: warning: {warning}", file=sys.stderr)
    from evaluation.closed_loop import run_closed_loop

    progress = None if args.quiet else _Progress(scenario.name, scenario.max_time)
    try:
        metrics, log = run_closed_loop(scenario, progress=progress)
    except KeyboardInterrupt:
        sys.stderr.write("\ninterrupted, nothing written\n")
        return 130
    if progress:
        progress.done()
    _write_outputs(Path(args.out), metrics, scenario, log, plots=not args.no_plots)
    print(json.dumps({k: metrics[k] for k in ("scenario", "success", "outcome", "final_position_error_m",
                                              "path_max_error_m", "max_abs_hitch_rad", "collisions")}))
    print(f"wrote {Path(args.out) / 'metrics.json'}" + ("" if args.no_plots else " and plots"))
    if metrics["outcome"] == "no_route":
        print(f"{parser.prog}: no route: {metrics['no_route']}", file=sys.stderr)
    return 0 if metrics["success"] else 1


# -- tt-paper -----------------------------------------------------------------------------

PAPER_SCENARIOS = ("forward_obstacles", "backward_obstacles", "forward_circle", "backward_circle")
# the paper's reported figures: max tracking error [cm] (multiple / single shooting)
PAPER_MAX_ERROR_CM = {("forward_circle", "multiple"): 16.4, ("backward_circle", "multiple"): 11.1,
                      ("forward_circle", "single"): 25.2, ("backward_circle", "single"): 20.1}
PAPER_FINAL_ERROR_M = {"forward_obstacles": 0.05, "backward_obstacles": 0.05}


def _paper_job(job: tuple) -> dict:
    kind, path, shooting, mode, *solver = job
    solver = solver[0] if solver else None
    from evaluation.closed_loop import run_closed_loop

    scenario = _load(path, shooting if kind == "nmpc" else None, solver, mode if kind == "nmpc" else None)
    t0 = time.perf_counter()
    if kind == "pure_pursuit":
        from evaluation.baseline import run_pure_pursuit

        metrics, _ = run_pure_pursuit(scenario)
    else:
        metrics, _ = run_closed_loop(scenario)
    metrics["controller"] = "pure pursuit" if kind == "pure_pursuit" else f"NMPC {shooting}"
    if kind == "nmpc" and scenario.path is not None:
        metrics["controller"] += f" ({mode})"
    if solver:
        metrics["controller"] += f" ({solver})"
    metrics["wall_time_s"] = time.perf_counter() - t0
    if scenario.path is not None:      # the physical bound of the start, beside the tracking figures
        metrics["bound_m"] = _scenario_bound(path)
    return metrics


@functools.lru_cache(maxsize=None)
def _scenario_bound(path: str) -> float | None:
    """``tt-bound``'s figure of a scenario file: the same for all of its rows (it depends on the start,
    the path and the limits, not on the shooting, solver or mode), so solved once per worker. None
    when the path asks for more than the limits somewhere or the bound does not cover the whole path."""
    from evaluation.bound import min_max_path_error
    from nmpc_planner.feasibility import path_limits

    scenario = _load(path, None, None, None)
    if path_limits(scenario.vehicle, scenario.settings, scenario.path, scenario.direction_sign()):
        return None     # beyond the limits somewhere: tt-bound prints the finding, not a bound
    bound = min_max_path_error(scenario)
    return bound.error_m if bound.whole else None


def _fmt(v, scale=1.0, digits=1):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v * scale:.{digits}f}"


def paper_table(rows: list[dict]) -> str:
    head = ("| scenario | controller | success | final error [cm] | path max [cm] | path RMSE [cm] | paper max [cm] "
            "| bound [cm] | min clearance [m] | max abs hitch / limit [rad] | solve median / p95 [ms] |")
    lines = [head, "|" + "---|" * 11]
    for m in rows:
        shooting = m["shooting"]
        paper = PAPER_MAX_ERROR_CM.get((m["scenario"], shooting)) if m["controller"].startswith("NMPC") else None
        if paper is None and m["scenario"] in PAPER_FINAL_ERROR_M and m["controller"].startswith("NMPC"):
            paper_s = f"final {PAPER_FINAL_ERROR_M[m['scenario']] * 100:.0f}"
        else:
            paper_s = "-" if paper is None else f"{paper:.1f}"
        st = m["solve_time_ms"]
        lines.append(
            f"| {m['scenario']} | {m['controller']} | {'yes' if m['success'] else 'no (' + m['outcome'] + ')'} "
            f"| {_fmt(m['final_position_error_m'], 100)} | {_fmt(m['path_max_error_m'], 100)} "
            f"| {_fmt(m['path_rmse_m'], 100)} | {paper_s} | {_fmt(m.get('bound_m'), 100)} "
            f"| {_fmt(m['min_clearance_m'], 1, 2)} "
            f"| {m['max_abs_hitch_rad']:.3f} / {m['hitch_limit_rad']:.2f} "
            f"| {_fmt(st['median'])} / {_fmt(st['p95'])} |")
    return "\n".join(lines)


def paper_main(argv: Sequence[str] | None = None) -> int:
    parser = _Parser(prog="tt-paper", description="Reproduce the paper's results table (headless).")
    parser.add_argument("--out", required=True, help="folder for results.json and results.md")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/paper.md (make: docs/results)")
    parser.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    parser.add_argument("--scenario-dir", default=None, help="folder of the scenario files (default: the package's)")
    parser.add_argument("--scenarios", nargs="+", choices=PAPER_SCENARIOS, default=list(PAPER_SCENARIOS),
                        help="which of the paper's scenarios to run (default: all four)")
    args = parser.parse_args(argv)
    from concurrent.futures import ProcessPoolExecutor

    from tt_common.resources import package_share

    sdir = Path(args.scenario_dir) if args.scenario_dir else package_share("config", "scenarios")
    jobs = []
    for name in args.scenarios:
        for shooting in ("multiple", "single"):
            jobs.append(("nmpc", str(sdir / f"{name}.yaml"), shooting, "preview"))
        if "obstacles" in name:     # single shooting with its own real-time iteration (Gauss-Newton, dense QP)
            jobs.append(("nmpc", str(sdir / f"{name}.yaml"), "single", "preview", "rti"))
        if "circle" in name:
            jobs.append(("nmpc", str(sdir / f"{name}.yaml"), "multiple", "lookahead"))
            jobs.append(("pure_pursuit", str(sdir / f"{name}.yaml"), "multiple", "preview"))
            jobs.append(("nmpc", str(sdir / f"{name}_paper_start.yaml"), "multiple", "preview"))
    try:
        for _, path, *_ in jobs:
            _load(path, None, None, None)
    except ConfigError as exc:
        return _fail_config(parser.prog, exc)
    from concurrent.futures import as_completed

    from evaluation.progress import Progress

    t0 = time.perf_counter()
    progress = Progress(len(jobs), "tt-paper", unit=" runs")
    rows: list = [None] * len(jobs)
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = {pool.submit(_paper_job, job): i for i, job in enumerate(jobs)}
        for f in as_completed(futures):
            m = rows[futures[f]] = f.result()
            progress.write(f"{m['scenario']} {m['controller']}: {m['outcome']}")
            progress.update(sum(r is not None for r in rows))
    progress.close()
    table = paper_table(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    (out / "results.md").write_text(table + "\n", encoding="utf-8")
    print(table)
    print(f"\n{len(rows)} runs in {time.perf_counter() - t0:.0f} s; wrote {out / 'results.md'}")
    if args.report:
        from evaluation.reports import write_report
        write_report("paper", "Paper comparison (headless)", "make paper", paper_headline(rows),
                     PAPER_NOTE + "\n\n" + table, Path(args.report))
    # the default controller (multiple shooting, preview) must succeed on the paper's scenarios
    default_rows = [r for r in rows if r["controller"].startswith("NMPC") and r["shooting"] == "multiple"
                    and r["mode"] != "lookahead" and "paper_start" not in r["scenario"]]
    return 0 if all(r["success"] for r in default_rows) else 1


PAPER_NOTE = ("The paper's four scenarios on the headless plant (the kinematic model integrated with RK4 at 20 "
              "substeps per control step), with the paper's planner settings, against the figures of its results "
              "tables. Columns: path errors against the reference path, final error at the goal, the physical "
              "bound on the max path error from the start (`tt-bound` over the whole path: no controller beats it; "
              "0 for a start in the path's steady state), clearance from the obstacles' true circles, the largest "
              "hitch angle against its limit, and the solve time. The `_paper_start` rows start on the path with "
              "the hitch straight, as the paper does; the planner plans that transient (docs/results/transients.md).")


def paper_headline(rows: list[dict]) -> str:
    """The multiple-shooting NMPC's circle errors against the paper's, and the obstacle missions."""
    parts = []
    for m in rows:
        if m["controller"] != "NMPC multiple (preview)" or "paper_start" in m["scenario"]:
            continue
        paper = PAPER_MAX_ERROR_CM.get((m["scenario"], "multiple"))
        if paper is not None and m["path_max_error_m"] is not None:
            parts.append(f"{m['scenario']} max path error {100 * m['path_max_error_m']:.1f} cm (paper {paper:.1f} cm)")
    missions = [m for m in rows if m["controller"] == "NMPC multiple" and "obstacles" in m["scenario"]]
    if missions:
        parts.append(f"obstacle missions {sum(m['success'] for m in missions)}/{len(missions)} succeed")
    single = [m for m in rows if m["controller"] == "NMPC single" and "obstacles" in m["scenario"]]
    single_rti = [m for m in rows if m["controller"] == "NMPC single (rti)" and "obstacles" in m["scenario"]]
    if single:
        part = f"single shooting {sum(m['success'] for m in single)}/{len(single)} of them (IPOPT)"
        if single_rti:
            part += f", {sum(m['success'] for m in single_rti)}/{len(single_rti)} with rti"
        parts.append(part)
    return "; ".join(parts)


# -- tt-bound -------------------------------------------------------------------------------

def bound_main(argv: Sequence[str] | None = None) -> int:
    parser = _Parser(prog="tt-bound", description="Smallest achievable max path error of a scenario's "
                     "start (an OCP that minimises the max distance to the path over the whole mission), and "
                     "of each curvature change faster than the hitch can follow, from the steady state before it.")
    parser.add_argument("scenario", help="scenario YAML file with a path")
    parser.add_argument("--steps", type=int, default=None,
                        help="stages of the bound OCP at the scenario's dt (default: the whole path)")
    args = parser.parse_args(argv)
    try:
        scenario = _load(args.scenario, None, None, None)
    except ConfigError as exc:
        return _fail_config(parser.prog, exc)
    if scenario.path is None:
        return _fail_config(parser.prog, ConfigError(f"{args.scenario}: path: the bound needs a path"))
    if args.steps is not None and not 1 <= args.steps <= 5000:
        return _fail_config(parser.prog, ConfigError(f"--steps: must be within [1, 5000], got {args.steps}"))
    from nmpc_planner.feasibility import change_bounds, path_limits
    from nmpc_planner.transient import TransientError

    findings = path_limits(scenario.vehicle, scenario.settings, scenario.path, scenario.direction_sign())
    if findings:    # tracked at the limit, off the path: the finding is the answer, not a bound
        print(json.dumps({"scenario": scenario.name, "min_max_path_error_m": None, "path_check": findings}))
        return 0
    from evaluation.bound import BoundError, min_max_path_error

    try:
        bound = min_max_path_error(scenario, args.steps)
    except BoundError as exc:
        sys.stderr.write(f"{parser.prog}: {exc}\n")
        return 1
    changes = [{"from_m": round(a, 3), "to_m": round(b, 3), "hitch_rate_ratio": round(ratio, 3),
                "bound_m": None if isinstance(e, TransientError) else e}
               for a, b, ratio, e in change_bounds(scenario.vehicle, scenario.settings, scenario.path,
                                                   scenario.direction_sign())]
    # a bound over part of the path is printed under its own key, never as the path's bound
    key = "min_max_path_error_m" if bound.whole else "partial_bound_m"
    print(json.dumps({"scenario": scenario.name, key: bound.error_m, "covers": bound.label(),
                      "covered_m": round(bound.covered_m, 3), "path_length_m": round(bound.length_m, 3),
                      "curvature_changes": changes}))
    return 0
