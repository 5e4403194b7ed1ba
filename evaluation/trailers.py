"""Missions of vehicles with two and three trailers, headless: ``docs/results/trailers.md``.

    python -m evaluation.trailers [--report docs/results] [--out DIR]

Runs each scenario of :data:`SCENARIOS` (the paper's circles and obstacle missions scaled to the
two-trailer vehicle ``config/vehicles/two_trailers.yaml``, a reversing start folded on each hitch, and
the circles with three trailers) through :func:`evaluation.closed_loop.run_closed_loop` and writes one
table: outcome, path error, final error, every hitch's largest angle against its limit and the solve
times. A mission that fails is a row like the others, with its reason.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from evaluation.closed_loop import run_closed_loop
from evaluation.reports import cm, write_report
from evaluation.scenario import load_scenario
from tt_common.errors import ConfigError
from tt_common.resources import package_share

SCENARIOS = ("two_trailers_forward_circle", "two_trailers_backward_circle", "two_trailers_forward_obstacles",
             "two_trailers_backward_obstacles", "two_trailers_jackknife_hitch1", "two_trailers_jackknife_hitch2",
             "three_trailers_forward_circle", "three_trailers_backward_circle")
COMMAND = "make trailers"


def _ms(stats: dict, key: str) -> str:
    return "-" if stats.get(key) is None else f"{stats[key]:.1f}"


def run(out: Path | None = None) -> list[dict]:
    rows = []
    for name in SCENARIOS:
        scenario = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
        metrics, _ = run_closed_loop(scenario)
        metrics["solver_used"] = scenario.settings.solver
        rows.append(metrics)
        print(f"{name}: {metrics['outcome']}", file=sys.stderr, flush=True)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            (out / f"{name}.json").write_text(json.dumps(metrics, indent=1))
    return rows


def report(rows: list[dict]) -> tuple[str, str]:
    """``(headline, body)`` of the table."""
    lines = ["| mission | trailers | solver | outcome | path max / RMS [cm] | final error [cm] | "
             "hitch max per trailer / limit [rad] | solve median / p95 [ms] |",
             "|---|---|---|---|---|---|---|---|"]
    for m in rows:
        hitches = " / ".join(f"{h:.2f}" for h in m["max_abs_hitch_per_trailer_rad"])
        limits = " / ".join(f"{h:.2f}" for h in m["hitch_limits_rad"])
        why = m["outcome"] if m["success"] else f"**{m['outcome']}**" + (f" ({m['stalled']})" if m.get("stalled") else "")
        lines.append(f"| {m['scenario']} | {m['trailers']} | {m['solver_used']} | {why} | {cm(m['path_max_error_m'])} / "
                     f"{cm(m['path_rmse_m'])} | {cm(m['final_position_error_m'])} | {hitches} (limit {limits}) | "
                     f"{_ms(m['solve_time_ms'], 'median')} / {_ms(m['solve_time_ms'], 'p95')} |")
    ok = [m for m in rows if m["success"]]
    paths = [m["path_max_error_m"] for m in ok if m["path_max_error_m"] is not None]
    failed = [m["scenario"] for m in rows if not m["success"]]
    headline = (f"{len(ok)}/{len(rows)} missions with two and three trailers reach the goal without a collision, "
                "every hitch within its limit"
                + (f"; circles path max {max(paths) * 100:.1f} cm" if paths else "")
                + (f"; failing: {', '.join(failed)}" if failed else ""))
    body = "\n".join(lines) + """

The state is the last trailer's axle pose and one hitch angle per trailer; the OCP bounds each hitch by
its own limit and keeps body circles of every unit clear of the obstacles. The missions start at rest;
a jackknife start is judged from the moment every hitch is back within its limit.

What the planner does for one trailer only, and refuses with more (a one-line error naming the key):
the optimised route to a goal pose (`planner.route_optimize`; the coarse route is tracked instead, its
turns at the chain's tightest steady turn), planned transients (`planner.transient_plan`), the acados
backend, and the nodes and the simulator (`vehicle.extra_trailer_length` with the ROS nodes)."""
    return headline, body


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.trailers", description=__doc__.splitlines()[0])
    parser.add_argument("--report", default=None, help="write trailers.md into this directory (docs/results)")
    parser.add_argument("--out", default=None, help="also write each mission's metrics.json here")
    args = parser.parse_args(argv)
    try:
        rows = run(Path(args.out) if args.out else None)
    except ConfigError as exc:
        print(f"trailers: error: {exc}", file=sys.stderr)
        return 2
    headline, body = report(rows)
    print(headline)
    if args.report:
        write_report("trailers", "Two and three trailers (headless)", COMMAND, headline, body, Path(args.report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
