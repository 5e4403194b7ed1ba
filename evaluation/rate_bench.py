"""Control rates: the paper's circles with control steps at 5, 12.5, 25 and 50 Hz (``make rates``;
docs/results/rates.md).

Each rate runs twice on the headless plant, the ``rti`` solver, side by side in one run:

- equal grid: the OCP's grid is the control period (``dt`` = period), its horizon the paper's 12 s
  (``horizon_time``), so the stages grow with the rate;
- OCP grid 0.2 s: the paper's grid and N = 60, stepped at the control rate (``control_period``).

Per run: path RMSE and max, final position error, and the control step's median / p95 / p99 wall
time against the period it has to fit in.
"""

from __future__ import annotations

import dataclasses
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Sequence

import numpy as np

SCENARIOS = ("forward_circle", "backward_circle")
PERIODS = (0.2, 0.08, 0.04, 0.02)
"""The control periods [s]: 5 (the paper's), 12.5, 25 and 50 Hz."""
GRID = 0.2
"""The OCP grid of the runs stepped at a shorter control period [s]."""
HORIZON = 12.0
"""The horizon of every run [s] (the paper's 60 steps of 0.2 s)."""


def run(job: tuple[str, float, str]) -> dict:
    """One closed loop: scenario name, control period [s], ``equal`` or ``grid``."""
    from evaluation.closed_loop import run_closed_loop
    from evaluation.scenario import load_scenario
    from tt_common.resources import package_share

    name, period, kind = job
    sc = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
    dt = period if kind == "equal" else GRID
    settings = dataclasses.replace(sc.settings, solver="rti", dt=dt, horizon_time=HORIZON,
                                   control_period=0.0 if kind == "equal" else period).validate()
    metrics, log = run_closed_loop(dataclasses.replace(sc, settings=settings))
    ms = 1e3 * np.asarray(log.solve_time_s)
    return {"scenario": name, "period": period, "kind": kind, "steps": settings.steps, "dt": dt,
            "success": metrics["success"], "outcome": metrics["outcome"],
            "path_rmse_m": metrics["path_rmse_m"], "path_max_m": metrics["path_max_error_m"],
            "final_m": metrics["final_position_error_m"],
            "median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "p99_ms": float(np.percentile(ms, 99)), "late": float(np.mean(ms > 1e3 * period))}


def table(rows: list[dict]) -> str:
    lines = ["| scenario | rate [Hz] | OCP grid | stages | success | path RMSE / max [cm] | final [cm] "
             "| step median / p95 / p99 [ms] | steps longer than the period |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        grid = "equal (dt = period)" if r["kind"] == "equal" else f"{r['dt']:g} s"
        lines.append(f"| {r['scenario']} | {1 / r['period']:g} | {grid} | {r['steps']} | "
                     f"{'yes' if r['success'] else 'NO (' + r['outcome'] + ')'} | "
                     f"{100 * r['path_rmse_m']:.2f} / {100 * r['path_max_m']:.2f} | {100 * r['final_m']:.1f} | "
                     f"{r['median_ms']:.2f} / {r['p95_ms']:.2f} / {r['p99_ms']:.2f} | {100 * r['late']:.1f} % |")
    return "\n".join(lines)


def report(rows: list[dict]) -> tuple[str, str]:
    """``(headline, body)``: at each rate above the paper's, the step time and the accuracy of both grids."""
    parts = []
    for period in PERIODS[1:]:
        eq = [r for r in rows if r["period"] == period and r["kind"] == "equal"]
        gr = [r for r in rows if r["period"] == period and r["kind"] == "grid"]
        ratio = np.median([e["median_ms"] for e in eq]) / np.median([g["median_ms"] for g in gr])
        worst = max(abs(g["path_rmse_m"] - e["path_rmse_m"]) for g, e in zip(gr, eq))
        parts.append(f"{1 / period:g} Hz: {ratio:.1f}x faster steps on the 0.2 s grid, path RMSE within "
                     f"{100 * worst:.2f} cm of the equal grid")
    headline = "; ".join(parts)
    body = "\n\n".join([
        "The paper's circles (`config/scenarios/forward_circle.yaml`, `backward_circle.yaml`) on the headless "
        "plant with the `rti` solver, the control step called at each rate. *Equal grid*: the OCP's `dt` is the "
        "control period and its horizon 12 s (`planner.horizon_time`), so the stages grow with the rate. "
        "*0.2 s grid*: the paper's 60 stages of 0.2 s, stepped at the rate (`planner.control_period`): the "
        "first stage's rate limits are one period's, the warm start shifts by one period.",
        table(rows),
    ])
    return headline, body


def main(argv: Sequence[str] | None = None) -> int:
    from evaluation.cli import _Parser
    from evaluation.reports import write_report

    parser = _Parser(prog="python -m evaluation.rate_bench", description=__doc__.splitlines()[0])
    parser.add_argument("--report", metavar="DIR", help="write DIR/rates.md (make: docs/results)")
    parser.add_argument("--jobs", type=int, default=2, help="runs at once (default 2)")
    args = parser.parse_args(argv)
    jobs = [(name, period, kind) for name in SCENARIOS for period in PERIODS
            for kind in (("equal",) if period == GRID else ("equal", "grid"))]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = []
        for row in pool.map(run, jobs):
            print(table([row]).splitlines()[-1], flush=True)
            rows.append(row)
    headline, body = report(rows)
    print(headline)
    if args.report:
        write_report("rates", "Control rates", "make rates", headline, body, Path(args.report))
    return 0 if all(r["success"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
