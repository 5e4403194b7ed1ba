"""``tt-transients``: path missions started off the path's steady state against the physical bound
(``make transients``, docs/results/transients.md).

For each scenario: the bound (``tt-bound`` over the whole path), and the headless NMPC's max path error
with planned transients (``planner.transient_plan: true``, the default) and without (the preview
reference from the first stage). Scenarios run two at a time, one process each.
"""

from __future__ import annotations

import dataclasses
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Sequence

from evaluation.reports import cm

SCENARIOS = ("forward_circle_paper_start", "backward_circle_paper_start",
             "transient_forward_circle_r8_offset", "transient_backward_circle_r8_cw_hitch",
             "transient_backward_circle_r6_heading", "transient_forward_scurve_heading",
             "transient_backward_scurve_offset", "transient_forward_figure8_hitch",
             "transient_backward_figure8_offset")
MARGIN = 0.10
"""The NMPC's max path error counts as at the bound within this fraction of it ..."""
MARGIN_ABS = 0.03
"""... or within this many metres."""



def within(nmpc: float, bound: float) -> bool:
    return nmpc <= bound * (1.0 + MARGIN) or nmpc <= bound + MARGIN_ABS


def measure(name: str) -> dict:
    """One scenario: its start's offset, the bound, and both closed loops."""
    from evaluation.bound import min_max_path_error
    from evaluation.closed_loop import run_closed_loop
    from evaluation.scenario import load_scenario
    from nmpc_planner.transient import steady_offset
    from tt_common.resources import package_share

    scenario = load_scenario(package_share("config", "scenarios", f"{name}.yaml"))
    bound = min_max_path_error(scenario)
    row = {"scenario": name, "direction": scenario.direction, "bound_m": bound.error_m, "bound_covers": bound.label(),
           "offset": steady_offset(scenario.path, scenario.vehicle, scenario.direction_sign(), scenario.start)}
    for key, planned in (("planned", True), ("unplanned", False)):
        variant = dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings, transient_plan=planned))
        metrics, _ = run_closed_loop(variant)
        row[key] = metrics
    return row


def table(rows: list[dict]) -> str:
    lines = ["| scenario | direction | start: offset [m] / yaw err / hitch err [rad] | bound [cm] | "
             "NMPC, planned transients: max [cm] (/ bound) | success, final [cm] | transients, longest solve [s] | "
             "NMPC, path from the first stage: max [cm] (/ bound) | success |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        p, u, b = r["planned"], r["unplanned"], r["bound_m"]
        d, yaw, hitch = r["offset"]
        solve = p["transient_solve_time_s"]
        covers = r.get("bound_covers", "whole path")
        partial = "" if covers == "whole path" else f" ({covers})"
        lines.append(
            f"| {r['scenario']} | {r['direction']} | {d:.2f} / {yaw:.2f} / {hitch:.2f} | {cm(b)}{partial} | "
            f"{cm(p['path_max_error_m'])} ({p['path_max_error_m'] / b:.2f}) | "
            f"{'yes' if p['success'] else 'NO (' + p['outcome'] + ')'}, {cm(p['final_position_error_m'])} | "
            f"{p['transients_planned']}, {'-' if solve is None else f'{solve:.1f}'} | "
            f"{cm(u['path_max_error_m'])} ({u['path_max_error_m'] / b:.2f}) | "
            f"{'yes' if u['success'] else 'NO (' + u['outcome'] + ')'} |")
    return "\n".join(lines)


def report(rows: list[dict]) -> tuple[str, str]:
    """``(headline, body)`` of docs/results/transients.md."""
    ok = [within(r["planned"]["path_max_error_m"], r["bound_m"]) and r["planned"]["success"] for r in rows]
    ok_u = [within(r["unplanned"]["path_max_error_m"], r["bound_m"]) and r["unplanned"]["success"] for r in rows]
    worst = max(r["planned"]["path_max_error_m"] / r["bound_m"] for r in rows)
    headline = (f"{sum(ok)}/{len(rows)} off-steady starts within 10 % of the bound (worst {worst:.2f} x); "
                f"{sum(ok_u)}/{len(rows)} without planned transients")
    body = "\n\n".join([
        "Path missions from starts off the path's steady state (a lateral offset, a heading error, the hitch "
        "straight on a curve) on the paper's circles, circles of other radii and directions, an S-curve and a "
        "figure eight, forward and reversing (`config/scenarios/*paper_start.yaml`, `transient_*.yaml`), on the "
        "headless plant. The bound is `tt-bound` over the whole path: the smallest max path error any "
        "controller driving in one direction can reach from the start (`evaluation/bound.py`). The "
        "NMPC's max path error is measured against the given path over the whole mission.",
        "With planned transients the planner first solves the min-max problem of the bound from the start "
        "and tracks its solution, and plans again from where it is when a curvature change comes within "
        "reach (`nmpc_planner/transient.py`); a plan that does not settle on the path before it ends is "
        "not used. Without, the preview reference puts the steady hitch at every stage from the first.",
        table(rows),
    ])
    return headline, body


def main(argv: Sequence[str] | None = None) -> int:
    from evaluation.cli import _Parser
    from evaluation.reports import write_report

    parser = _Parser(prog="tt-transients", description=__doc__.splitlines()[0])
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/transients.md (make: docs/results)")
    parser.add_argument("--jobs", type=int, default=2, help="scenarios run at once (default 2)")
    parser.add_argument("scenarios", nargs="*", default=list(SCENARIOS), help="scenario names (default: all)")
    args = parser.parse_args(argv)
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = []
        for row in pool.map(measure, args.scenarios):
            p = row["planned"]
            print(f"{row['scenario']}: bound {cm(row['bound_m'])} cm, planned {cm(p['path_max_error_m'])} cm "
                  f"({'success' if p['success'] else p['outcome']}), unplanned "
                  f"{cm(row['unplanned']['path_max_error_m'])} cm", flush=True)
            rows.append(row)
    headline, body = report(rows)
    print(headline)
    if args.report:
        write_report("transients", "Transients vs. the bound", "make transients", headline, body,
                     Path(args.report))
    return 0 if all(within(r["planned"]["path_max_error_m"], r["bound_m"]) for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
