"""``tt-fields``: seeded random obstacle fields, forward and backward: local minima of the route search.

Each field: start at (0, 0), goal 32 m further along x (heading +x forward, -x facing when
reversing, trailer first), 4-6 circular obstacles of radius 0.8-2.0 m between x = 8 and
24 m, at least one of them on the straight line, every pair at least 4.5 m apart edge to
edge so that a passage exists, none within 3 m of the start or goal poses. The missions run
headless (kinematic plant); the summary reports success rate, collisions and hitch
violations, and exits 1 below the 95 % target.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

GOAL_X = 32.0


def field(seed: int, direction: str, vehicle_params: str | None = None, scale: float = 1.0) -> dict:
    """A scenario mapping (the YAML structure) for one seeded field. ``vehicle_params``: a preset whose
    vehicle and planner tuning the field takes (instead of the paper's vehicle and the fields' own
    tuning), with the field ``scale`` times as large (positions, radii, gaps, the box, the goal's
    tolerance and the time). The obstacles drawn for a seed do not depend on either."""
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
    k = scale
    data = {
        "name": f"field_{seed:02d}_{direction}",
        "direction": direction,
        "limits": {"speed_max": 0.5, "steering_max": 0.5, "hitch_max": 0.7, "x_range": [-10.0, 45.0],
                   "y_range": [-15.0, 15.0]},
        "planner": {"dt": 0.2, "horizon": 40, "solver": "ipopt"},
        "start": {"x": 0.0, "y": 0.0, "yaw": yaw, "hitch": 0.0},
        "goal": {"x": GOAL_X * k, "y": 0.0, "yaw": yaw, "tolerance": 0.1, "yaw_tolerance": 0.1},
        "obstacles": [{"x": round(o[0] * k, 2), "y": round(o[1] * k, 2), "radius": round(o[2] * k, 2)}
                      for o in obstacles],
        "max_time": 300.0,
    }
    if vehicle_params is not None:
        data.update({"vehicle_params": vehicle_params,
                     "limits": {"x_range": [-10.0 * k, 45.0 * k], "y_range": [-15.0 * k, 15.0 * k]},
                     "planner": {}, "max_time": 300.0 * k})
        data["goal"]["tolerance"] = 0.1 * k
    return data


def field_row(row: dict) -> dict:
    """The fields table's row of one case of a batch (``evaluation.batch``); a crashed or timed-out
    case counts as a failed field."""
    m = row.get("metrics") or {}
    name = row.get("labels", {}).get("field", row["case"])
    if not m:
        return {"field": name, "success": False, "outcome": row["outcome"], "collisions": 0, "hitch_violation": False,
                "final_error_m": None, "final_yaw_error_rad": None, "replans": 0, "sim_time_s": None, "obstacles": None}
    return {"field": name, "success": bool(m["success"]), "outcome": m["outcome"], "collisions": m["collisions"],
            "hitch_violation": bool(m["max_abs_hitch_rad"] > m["hitch_limit_rad"] + 1e-3),
            "final_error_m": round(m["final_position_error_m"], 3),
            "final_yaw_error_rad": round(m["final_yaw_error_rad"], 3), "replans": m.get("replans", 0),
            "sim_time_s": m["sim_time_s"], "obstacles": row.get("labels", {}).get("obstacles")}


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


def percent(rate: float) -> str:
    """``rate`` (0-1) as a percentage that never rounds a shortfall up: 199/200 is 99.5 %, not 100 %."""
    return f"{math.floor(rate * 1000 + 1e-9) / 10:g} %"


def fields_table(rows: list[dict]) -> str:
    """Markdown table of a ``tt-fields`` run, one row per direction. The final errors are those of the
    missions that drove: a mission refused before moving (``no_route``) is counted apart."""
    lines = ["| direction | fields | succeeded | collisions | hitch violations | refused (no route) "
             "| final error median / max [cm] | final yaw error max [rad] | route re-plans "
             "| mission time median / max [s] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    summary = summarize(rows)
    for d, sel in by_direction(rows).items():
        s = summary[d]
        refused = sum(r.get("outcome") == "no_route" for r in sel)
        drove = [r for r in sel if r.get("outcome") != "no_route"]
        err = np.array([r["final_error_m"] for r in drove if r["final_error_m"] is not None] or [np.nan]) * 100
        t = np.array([r["sim_time_s"] for r in drove if r["sim_time_s"] is not None] or [np.nan])
        lines.append(f"| {d} | {s['fields']} | {sum(r['success'] for r in sel)} ({percent(s['success_rate'])}) "
                     f"| {s['collisions']} | {s['hitch_violations']} | {refused} | {np.median(err):.1f} / {err.max():.1f} "
                     f"| {max((r['final_yaw_error_rad'] for r in sel if r['final_yaw_error_rad'] is not None), default=np.nan):.3f} | {sum(r['replans'] for r in sel)} "
                     f"| {np.median(t):.0f} / {t.max():.0f} |")
    return "\n".join(lines)


FIELDS_REPORT = {"name": "fields", "title": "Random obstacle fields (headless)", "summary": "fields"}


def suite(count: int) -> dict:
    """The batch suite of ``count`` seeded fields per direction (config/suites/fields.yaml has 20)."""
    return {"suite": "fields", "description": FIELDS_NOTE, "mode": "headless", "timeout": 900,
            "report": {**FIELDS_REPORT, "command": f"tt-fields --count {count}"},
            "cases": [{"fields": {"seeds": [0, count], "directions": ["forward", "backward"]}}]}


def main(argv: Sequence[str] | None = None) -> int:
    """``tt-fields --count N``: shorthand for a batch of N fields per direction (evaluation.batch)."""
    from evaluation.batch import BatchOptions, execute, parse_suite
    from evaluation.cli import _Parser
    from tt_common.errors import ConfigError

    parser = _Parser(prog="tt-fields", description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=20, help="fields per direction")
    parser.add_argument("--workers", type=int, default=None, help="cases at a time (default: the number of cores)")
    parser.add_argument("--ray", metavar="ADDRESS", help="run on a Ray cluster (host:port, or auto)")
    parser.add_argument("--out", default="out/fields", help="results folder (results.jsonl, summary.md, cases/)")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/fields.md (make: docs/results)")
    args = parser.parse_args(argv)
    if not 1 <= args.count <= 100000 or (args.workers is not None and args.workers < 1):
        parser.error("--count must be within [1, 100000] and --workers >= 1")
    try:
        fields_suite = parse_suite(suite(args.count), "tt-fields", Path("."))
    except ConfigError as exc:
        sys.stderr.write(f"tt-fields: error: {exc}\n")
        return 2
    return execute(fields_suite, BatchOptions(Path(args.out), args.workers, args.ray, fresh=True,
                                                     report=args.report))


if __name__ == "__main__":
    sys.exit(main())
