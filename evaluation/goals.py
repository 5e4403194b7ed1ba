"""Seeded random goal poses, as a user sends them: point-to-point missions in a yard.

Each case starts at (0, 0) at rest, the hitch straight, and asks for a goal pose of the trailer
axle drawn from the seed:

* ``forward`` and ``backward``: the goal 8-40 m away at a bearing within +-60 deg of the start's
  direction of travel (the trailer's heading forward, the opposite reversing), its heading within
  +-150 deg of the start's;
* ``auto``: the same, or (every third seed, cases ``*_yard``) a goal beside or behind the start
  (bearing 60-180 deg either side, 6-20 m away) in a tight yard, where one direction alone often
  has no room and a change of direction (a cusp) is needed, and some goals no manoeuvre with one
  cusp reaches.

0-3 circular obstacles (radius 0.5-2 m) lie anywhere in the rectangle spanned by the start and the
goal (widened by 6 m), none within the vehicle's reach of the start or goal poses. The position
box is 120 m x 120 m around the start; in the tight yard it is that rectangle widened by
:data:`YARD_MARGIN` only. Solver ``rti``, speed 1 m/s, tolerances 0.1 m / 0.1 rad; the missions
run headless (kinematic plant). ``tt-batch config/suites/goals.yaml`` (``make goals``) runs them.
"""

from __future__ import annotations

import math

import numpy as np

from nmpc_planner.feasibility import vehicle_clearance
from tt_common.vehicle import VehicleParams

BOX = 60.0
"""Half side of the position box around the start [m]."""
YARD_MARGIN = 7.5
"""The box of a goal beside or behind the start: the rectangle of start and goal widened by this [m]."""
DIRECTIONS = ("forward", "backward", "auto")


def goal_case(seed: int, direction: str) -> dict:
    """A scenario mapping (the YAML structure) for one seeded goal pose."""
    if direction not in DIRECTIONS:
        raise ValueError(f"direction: one of {', '.join(DIRECTIONS)}, got {direction!r}")
    rng = np.random.default_rng([seed, DIRECTIONS.index(direction)])
    start_yaw = 0.0 if direction != "backward" else math.pi
    travel = 0.0                      # the start's direction of travel is +x in every group
    beside = direction == "auto" and seed % 3 == 0
    if beside:
        bearing = float(rng.choice([-1.0, 1.0]) * rng.uniform(math.radians(60), math.pi))
        distance = float(rng.uniform(6.0, 20.0))
    else:
        bearing = float(rng.uniform(-math.radians(60), math.radians(60)))
        distance = float(rng.uniform(8.0, 40.0))
    gx, gy = distance * math.cos(travel + bearing), distance * math.sin(travel + bearing)
    goal_yaw = float(math.remainder(start_yaw + rng.uniform(-math.radians(150), math.radians(150)), 2 * math.pi))
    vehicle = VehicleParams.load()
    reach = vehicle.trailer_body_length + vehicle.tractor_length
    start_state = np.array([0.0, 0.0, start_yaw, 0.0])
    goal_state = np.array([gx, gy, goal_yaw, 0.0])
    count = int(rng.integers(0, 4))
    obstacles: list[list[float]] = []
    lo, hi = np.minimum([0.0, 0.0], [gx, gy]) - 6.0, np.maximum([0.0, 0.0], [gx, gy]) + 6.0
    for _ in range(200):
        if len(obstacles) == count:
            break
        ob = np.array([*rng.uniform(lo, hi), rng.uniform(0.5, 2.0)])
        if min(vehicle_clearance(vehicle, s, ob[None]) for s in (start_state, goal_state)) < 1.0 + 0.3:
            continue
        if any(math.hypot(ob[0] - o[0], ob[1] - o[1]) < ob[2] + o[2] + 1.0 for o in obstacles):
            continue
        if min(math.hypot(ob[0] - p[0], ob[1] - p[1]) for p in ((0.0, 0.0), (gx, gy))) < ob[2] + reach:
            continue
        obstacles.append([round(float(v), 2) for v in ob])
    box = [[-BOX, BOX], [-BOX, BOX]]
    if beside:
        box = [[round(min(0.0, gx) - YARD_MARGIN, 2), round(max(0.0, gx) + YARD_MARGIN, 2)],
               [round(min(0.0, gy) - YARD_MARGIN, 2), round(max(0.0, gy) + YARD_MARGIN, 2)]]
    return {
        "name": f"goal_{seed:03d}_{direction}" + ("_yard" if beside else ""),
        "direction": direction,
        "limits": {"speed_max": 1.0, "steering_max": 0.5, "hitch_max": 0.7, "x_range": box[0],
                   "y_range": box[1]},
        "planner": {"solver": "rti"},
        "start": {"x": 0.0, "y": 0.0, "yaw": start_yaw, "hitch": 0.0},
        "goal": {"x": round(gx, 3), "y": round(gy, 3), "yaw": round(goal_yaw, 4), "tolerance": 0.1,
                 "yaw_tolerance": 0.1},
        "obstacles": [{"x": o[0], "y": o[1], "radius": o[2]} for o in obstacles],
        "max_time": 300.0,
    }


GOALS_REPORT = {"name": "goals", "title": "Random goal poses (headless)", "summary": "goals"}


def _group(row: dict) -> tuple[str, str]:
    """``(direction, obstacles)`` of a case; the auto goals beside or behind the start, in a yard with
    little room, are a group of their own (``auto, tight yard``)."""
    labels = row.get("labels", {})
    direction = labels.get("direction", "?") + (", tight yard" if row["case"].endswith("_yard") else "")
    return direction, "with obstacles" if labels.get("obstacles") else "no obstacles"


def _violation(m: dict) -> bool:
    return bool(m) and m["max_abs_hitch_rad"] > m["hitch_limit_rad"] + 1e-3


def _ms(values: list[float]) -> str:
    if not values:
        return "-"
    return f"{np.median(values):.2f} / {np.percentile(values, 95):.2f}"


def summary(rows: list[dict]) -> tuple[str, str, bool]:
    """The goals table (per direction, with and without obstacles), the list of what did not reach its
    goal with the reason, the headline and the verdict: in the open yard >= 99 % of each direction
    reached; everywhere no timeout, no collision, no hitch violation, and whatever did not reach its
    goal refused or ended with a reason. The tight yard's goals are not all reachable (with at most
    one change of direction), so their share reached is reported, not required."""
    lines = ["| direction | obstacles | cases | reached | refused (no_route) | stalled | timeout | other | collisions "
             "| hitch violations | with a cusp | re-planned after a stall | planning median / p95 [s] "
             "| time to goal / planned travel at speed_max, median / max |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault(_group(r), []).append(r)
    order = sorted(groups, key=lambda g: (g[0].split(",")[0] not in DIRECTIONS, DIRECTIONS.index(g[0].split(",")[0])
                                          if g[0].split(",")[0] in DIRECTIONS else 0, g))
    per_direction: dict[str, list[dict]] = {}
    for g in order:
        sel = groups[g]
        per_direction.setdefault(g[0], []).extend(sel)
        ms = [r["metrics"] or {} for r in sel]
        outcome = [r["outcome"] for r in sel]
        plan = [m["maneuver_time_s"] for m in ms if m.get("maneuver_time_s") is not None]
        pace = [m["sim_time_s"] / (m["planned_travel_m"] / m["speed_max"]) for m in ms
                if m.get("success") and m.get("planned_travel_m") and m.get("maneuvers") == 1]
        again = sum((m.get("maneuvers") or 0) > 1 for m in ms)
        reached = sum(r["success"] for r in sel)
        other = sum(o not in ("goal", "no_route", "stalled", "timeout") for o in outcome)
        lines.append(f"| {g[0]} | {g[1]} | {len(sel)} | {reached} ({100 * reached / len(sel):.1f} %) "
                     f"| {outcome.count('no_route')} | {outcome.count('stalled')} | {outcome.count('timeout')} | {other} "
                     f"| {sum(m.get('collisions', 0) for m in ms)} | {sum(_violation(m) for m in ms)} "
                     f"| {sum((m.get('cusps') or 0) > 0 for m in ms)} | {again} | {_ms(plan)} "
                     + (f"| {np.median(pace):.2f} / {max(pace):.2f} |" if pace else "| - |"))
    misses = [r for r in rows if not r["success"]]
    text = "\n".join(lines)
    if misses:
        text += "\n\nNot reached:\n\n" + "\n".join(
            f"- {r['case']}: {r['outcome']}"
            + (f": {(r['metrics'] or {}).get('no_route') or (r['metrics'] or {}).get('stalled') or r.get('detail') or ''}")
            for r in misses)
    ok = True
    parts = []
    for d, sel in per_direction.items():
        ms = [r["metrics"] or {} for r in sel]
        reached = sum(r["success"] for r in sel)
        explained = all(r["outcome"] in ("goal", "no_route", "stalled") for r in sel)
        bad = sum(m.get("collisions", 0) for m in ms) + sum(_violation(m) for m in ms)
        ok = ok and (reached >= 0.99 * len(sel) or d.endswith("tight yard")) and explained and bad == 0
        parts.append(f"{d} {reached}/{len(sel)}")
    sel_all = [r["metrics"] or {} for r in rows]
    head = (f"{sum(r['success'] for r in rows)}/{len(rows)} random goal poses reached ({', '.join(parts)}), "
            f"{sum(r['outcome'] == 'timeout' for r in rows)} timeouts, "
            f"{sum(m.get('collisions', 0) for m in sel_all)} collisions, "
            f"{sum(_violation(m) for m in sel_all)} hitch violations, "
            f"{sum((m.get('cusps') or 0) > 0 for m in sel_all)} with a cusp")
    return text, head, ok


def figure(rows: list[dict], folder) -> "Path":
    """``folder/goals.png``: the trailer axle's track of a few missions (the first with a cusp, and the
    first of each direction with and without obstacles), with the obstacles, start and goal."""
    from pathlib import Path

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picked: list[dict] = []
    cusp = [r for r in rows if r["success"] and ((r["metrics"] or {}).get("cusps") or 0) > 0]
    picked += cusp[:2]
    for g in [(d, o) for d in (*DIRECTIONS, "auto, tight yard") for o in ("no obstacles", "with obstacles")]:
        first = next((r for r in rows if r["success"] and _group(r) == g and r not in picked
                      and (r["metrics"] or {}).get("track_xy")), None)
        if first is not None and len(picked) < 8:
            picked.append(first)
    fig, axes = plt.subplots(2, 4, figsize=(16, 8))
    for ax, r in zip(axes.ravel(), picked):
        m = r["metrics"]
        xy = np.asarray(m["track_xy"])
        ax.plot(xy[:, 0], xy[:, 1], "b-", lw=1.5, label="trailer axle")
        data = goal_case(int(r["labels"]["seed"]), r["labels"]["direction"])
        for ob in data["obstacles"]:
            ax.add_patch(plt.Circle((ob["x"], ob["y"]), ob["radius"], color="0.5"))
        for pose, colour in ((data["start"], "g"), (data["goal"], "r")):
            ax.arrow(pose["x"], pose["y"], 2.0 * math.cos(pose["yaw"]), 2.0 * math.sin(pose["yaw"]),
                     head_width=0.8, color=colour)
        segs = "/".join(m.get("segment_directions") or [])
        ax.set_title(f"{r['case']}\n{segs}, {m['sim_time_s']:.0f} s", fontsize=9)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(picked):]:
        ax.axis("off")
    fig.tight_layout()
    out = Path(folder) / "goals.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def fullstack_maneuvers(rows: list[dict]) -> tuple[str, bool]:
    """The goal missions of a full-stack batch: the final position and yaw errors, the segments planned
    and driven in order, the first planning's time; and whether every one reached its goal, driving its
    segments in the order planned."""
    lines = ["| scenario | final error [cm] / yaw error [rad] | segments planned | segments driven | planning [s] |",
             "|---|---|---|---|---|"]
    ok = bool(rows)
    for r in rows:
        m = r["metrics"] or {}
        planned = m.get("segment_directions") or []
        driven = m.get("segments_driven") or []
        ok = ok and bool(m.get("success")) and [d.split(" ", 1)[1] for d in driven] == planned
        err, yaw, plan = m.get("final_position_error_m"), m.get("final_yaw_error_rad"), m.get("maneuver_time_s")
        lines.append(f"| {r['case']} | {'-' if err is None else f'{100 * err:.1f}'} / {'-' if yaw is None else f'{yaw:.3f}'} "
                     f"| {', '.join(planned) or '-'} | {', '.join(driven) or '-'} | {'-' if plan is None else f'{plan:.2f}'} |")
    return "\n".join(lines), ok
