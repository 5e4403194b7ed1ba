"""``tt-fields``: seeded random obstacle fields, forward and backward (issue 7's local-minima test).

Each field: start at (0, 0), goal 32 m further along x (heading +x forward, -x facing when
reversing, trailer first), 4-6 circular obstacles of radius 0.8-2.0 m between x = 8 and
24 m, at least one of them on the straight line, every pair at least 4.5 m apart edge to
edge so that a passage exists, none within 3 m of the start or goal poses. The missions run
headless (kinematic plant); the summary reports success rate, collisions and hitch
violations, and exits 1 below the 95 % target.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from multiprocessing import Pool
from pathlib import Path
from typing import Sequence

import numpy as np

from evaluation.closed_loop import run_closed_loop
from evaluation.scenario import parse_scenario

GOAL_X = 32.0


def field(seed: int, direction: str) -> dict:
    """A scenario mapping (the YAML structure) for one seeded field."""
    rng = np.random.default_rng(seed)
    count = int(rng.integers(4, 7))
    obstacles: list[list[float]] = []
    tries = 0
    while len(obstacles) < count and tries < 2000:
        tries += 1
        r = float(rng.uniform(0.8, 2.0))
        on_line = not obstacles          # the first one blocks the straight line
        x = float(rng.uniform(10.0, 22.0))
        y = float(rng.uniform(-0.5, 0.5)) if on_line else float(rng.uniform(-8.0, 8.0))
        if any(math.hypot(x - o[0], y - o[1]) - r - o[2] < 4.5 for o in obstacles):
            continue
        obstacles.append([round(x, 2), round(y, 2), round(r, 2)])
    yaw = 0.0 if direction == "forward" else math.pi
    return {
        "name": f"field_{seed:02d}_{direction}",
        "direction": direction,
        "limits": {"speed_max": 0.5, "steering_max": 0.5, "hitch_max": 0.7, "x_range": [-10.0, 45.0],
                   "y_range": [-15.0, 15.0]},
        "planner": {"dt": 0.2, "horizon": 40, "solver": "ipopt"},
        "start": {"x": 0.0, "y": 0.0, "yaw": yaw, "hitch": 0.0},
        "goal": {"x": GOAL_X, "y": 0.0, "yaw": yaw, "tolerance": 0.1, "yaw_tolerance": 0.1},
        "obstacles": [{"x": o[0], "y": o[1], "radius": o[2]} for o in obstacles],
        "max_time": 300.0,
    }


def run_one(job: tuple[int, str]) -> dict:
    seed, direction = job
    data = field(seed, direction)
    scenario = parse_scenario(data, source=data["name"])
    metrics, _ = run_closed_loop(scenario)
    hitch_violation = metrics["max_abs_hitch_rad"] > metrics["hitch_limit_rad"] + 1e-3
    return {"field": data["name"], "success": metrics["success"], "outcome": metrics["outcome"],
            "collisions": metrics["collisions"], "hitch_violation": bool(hitch_violation),
            "final_error_m": round(metrics["final_position_error_m"], 3),
            "final_yaw_error_rad": round(metrics["final_yaw_error_rad"], 3), "replans": metrics.get("replans", 0),
            "sim_time_s": metrics["sim_time_s"], "obstacles": len(data["obstacles"])}


FIELDS_NOTE = ("Seeded random fields of circular obstacles between a start and a goal, forward and backward, on "
               "the headless plant (evaluation/fields.py draws them; the seed is the field's number).")


def by_direction(rows: list[dict]) -> dict[str, list[dict]]:
    """The run rows of each direction that has any."""
    groups = {d: [r for r in rows if r["field"].endswith(d)] for d in ("forward", "backward")}
    return {d: sel for d, sel in groups.items() if sel}


def summarize(rows: list[dict]) -> dict:
    return {d: {"fields": len(sel), "success_rate": sum(r["success"] for r in sel) / len(sel),
                "collisions": sum(r["collisions"] for r in sel),
                "hitch_violations": sum(r["hitch_violation"] for r in sel)}
            for d, sel in by_direction(rows).items()}


def fields_table(rows: list[dict]) -> str:
    """Markdown table of a ``tt-fields`` run, one row per direction."""
    lines = ["| direction | fields | succeeded | collisions | hitch violations | final error median / max [cm] "
             "| final yaw error max [rad] | route re-plans | mission time median / max [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    summary = summarize(rows)
    for d, sel in by_direction(rows).items():
        s = summary[d]
        err = np.array([r["final_error_m"] for r in sel]) * 100
        t = np.array([r["sim_time_s"] for r in sel])
        lines.append(f"| {d} | {s['fields']} | {sum(r['success'] for r in sel)} ({100 * s['success_rate']:.0f} %) "
                     f"| {s['collisions']} | {s['hitch_violations']} | {np.median(err):.1f} / {err.max():.1f} "
                     f"| {max(r['final_yaw_error_rad'] for r in sel):.3f} | {sum(r['replans'] for r in sel)} "
                     f"| {np.median(t):.0f} / {t.max():.0f} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-fields", description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=20, help="fields per direction")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default="out/fields/results.json")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/fields.md (make: docs/results)")
    args = parser.parse_args(argv)
    if args.count < 1 or args.jobs < 1:
        print("tt-fields: error: --count and --jobs must be >= 1", file=sys.stderr)
        return 2
    jobs = [(seed, d) for d in ("forward", "backward") for seed in range(args.count)]
    with Pool(args.jobs) as pool:
        rows = []
        for row in pool.imap(run_one, jobs):
            rows.append(row)
            print(json.dumps(row), flush=True)
    summary = summarize(rows)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"summary": summary, "runs": rows}, indent=2))
    print(json.dumps(summary))
    print(fields_table(rows))
    if args.report:
        from evaluation.reports import write_report
        total = sum(s["fields"] for s in summary.values())
        ok = sum(r["success"] for r in rows)
        head = (f"{ok}/{total} seeded random obstacle fields succeed (" + ", ".join(
            f"{d} {100 * s['success_rate']:.0f} %" for d, s in summary.items()) + f"), "
            f"{sum(s['collisions'] for s in summary.values())} collisions, "
            f"{sum(s['hitch_violations'] for s in summary.values())} hitch violations")
        write_report("fields", "Random obstacle fields (headless)", f"make fields (tt-fields --count {args.count})",
                     head, FIELDS_NOTE + "\n\n" + fields_table(rows), Path(args.report))
    ok = all(s["success_rate"] >= 0.95 and s["collisions"] == 0 and s["hitch_violations"] == 0
             for s in summary.values())
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
