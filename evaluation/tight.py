"""Seeded tight-space goals: turns in a lane, bays between two posts, parallel shifts.

Each case is a point-to-point mission under ``direction: auto`` that needs changes of direction, scaled
to the vehicle by its turning diameter ``D`` (the last trailer axle's tightest steady turn at the
route's hitch bound, twice its radius) and its body width ``W``:

* ``lane``: a lane 1.2-2 D wide (the trailer axle's position box), 6 D long; the start across the lane
  at random, the goal in the lane with the heading turned 90-180 deg either way;
* ``bay``: a bay between two posts (radius 0.3-0.6 m) beside a yard 1.5-2.5 D deep, 0.5-1 m to spare
  between the body and each post; the goal in the bay facing out of it (reversed in) or into it
  (driven in), the start in the yard;
* ``shift``: a strip W + 3-6 m wider than the shift (2-5 m, scaled by W) asked, the goal beside the
  start on the same heading.

The bay cases cover the bodies with more circles (tractor 4, trailer 8 per body) than the default, so
that a body with half a metre to spare on each side fits its covering circles between the posts. The
position box bounds the trailer axle (as in the OCP), the posts the whole body. Solver IPOPT (the
shipped default; a preset keeps its own), speed 1 m/s, tolerances 0.1 m / 0.1 rad, headless (kinematic plant).
``tt-batch config/suites/tight.yaml`` runs them.
"""

from __future__ import annotations

import math

import numpy as np

from nmpc_planner.model import chain_curvature
from tt_common.vehicle import VehicleParams

KINDS = ("lane", "bay", "shift")
HITCH_MAX = 0.7
"""The cases' hitch limit (the paper vehicle's); a preset keeps its own."""
BAY_CIRCLES = (4, 8)
"""Covering circles of the tractor and of each trailer in the bay cases."""


def _geometry(vehicle: VehicleParams, hitch_max: float) -> tuple[float, float]:
    """``(D, W)``: the turning diameter of the last trailer axle at the route's hitch bound [m], the body
    width [m]."""
    bound = 0.97 * hitch_max
    return 2.0 / chain_curvature((bound,) * vehicle.n_trailers, vehicle), vehicle.width


def tight_case(seed: int, kind: str, vehicle_params: str | None = None) -> dict:
    """A scenario mapping (the YAML structure) for one seeded tight-space goal."""
    if kind not in KINDS:
        raise ValueError(f"kind: one of {', '.join(KINDS)}, got {kind!r}")
    rng = np.random.default_rng([seed, KINDS.index(kind), 50])
    if vehicle_params is None:
        vehicle, hitch_max = VehicleParams.load(), HITCH_MAX
    else:
        from evaluation.scenario import parse_scenario
        probe = parse_scenario({"name": "probe", "vehicle_params": vehicle_params, "max_time": 1.0,
                                "start": {"x": 0.0, "y": 0.0, "yaw": 0.0}, "goal": {"x": 1.0, "y": 0.0, "yaw": 0.0}})
        vehicle, hitch_max = probe.vehicle, probe.settings.hitch_max
    D, W = _geometry(vehicle, hitch_max)
    obstacles: list[dict] = []
    planner: dict = {} if vehicle_params else {"solver": "ipopt"}     # a preset: its own solver
    if kind == "lane":
        width = float(rng.uniform(1.2, 2.0)) * D
        half = 0.5 * width
        box = [[-3.0 * D, 3.0 * D], [-half, half]]
        start = (0.0, float(rng.uniform(-half + 0.5 * W, half - 0.5 * W)), 0.0)
        turn = float(rng.choice([-1.0, 1.0]) * rng.uniform(math.radians(90), math.pi))
        goal = (float(rng.uniform(-0.5 * D, 0.5 * D)), float(rng.uniform(-half + 0.5 * W, half - 0.5 * W)), turn)
    elif kind == "bay":
        depth = float(rng.uniform(1.5, 2.5)) * D
        spare = float(rng.uniform(0.5, 1.0))
        radius = float(rng.uniform(0.3, 0.6))
        gx = float(rng.uniform(0.5 * D, 1.5 * D))
        into = bool(rng.integers(0, 2))            # driven in (True) or reversed in (False)
        # the bay's mouth on the yard's edge y = depth, the goal axle inside it
        gy = depth + 0.5
        yaw = math.pi / 2 if into else -math.pi / 2
        box = [[-0.5 * D, 2.5 * D], [-1.0 * D, depth + 1.0]]
        offset = 0.5 * W + spare + radius
        for side in (-1.0, 1.0):
            obstacles.append({"x": round(gx + side * offset, 2), "y": round(gy, 2), "radius": round(radius, 2)})
        start = (0.0, float(rng.uniform(-0.5 * D, 0.5 * D)), 0.0)
        goal = (gx, gy, yaw)
        planner.update({"tractor_circles": BAY_CIRCLES[0], "trailer_circles": BAY_CIRCLES[1]})
    else:
        shift = float(rng.uniform(2.0, 5.0)) * max(1.0, W)
        width = shift + W + float(rng.uniform(3.0, 6.0))
        lo = -0.5 * (width - shift)
        box = [[-3.0 * D, 3.0 * D], [lo, lo + width]]
        side = float(rng.choice([-1.0, 1.0]))
        start = (0.0, 0.0, 0.0)
        goal = (float(rng.uniform(-0.5 * D, 0.5 * D)), shift, 0.0)
        if side < 0:                               # the shift to the right: the strip mirrored
            box = [box[0], [-(lo + width), -lo]]
            goal = (goal[0], -shift, 0.0)
    data = {
        "name": f"tight_{seed:03d}_{kind}",
        "direction": "auto",
        "limits": {"speed_max": 1.0, "x_range": [round(v, 2) for v in box[0]],
                   "y_range": [round(v, 2) for v in box[1]]},
        "planner": planner,
        "start": {"x": round(start[0], 3), "y": round(start[1], 3), "yaw": round(start[2], 4)},
        "goal": {"x": round(goal[0], 3), "y": round(goal[1], 3), "yaw": round(goal[2], 4), "tolerance": 0.1,
                 "yaw_tolerance": 0.1},
        "obstacles": obstacles,
        "max_time": 600.0,
    }
    if vehicle_params is None:
        data["limits"].update({"steering_max": 0.5, "hitch_max": HITCH_MAX})
        data["start"]["hitch"] = 0.0
    else:
        data["vehicle_params"] = vehicle_params
    return data


TIGHT_REPORT = {"name": "tight", "title": "Tight spaces (headless)", "summary": "tight"}


def _group(row: dict) -> tuple[str, str]:
    labels = row.get("labels", {})
    return labels.get("vehicle", "paper"), labels.get("kind", "?")


def _pct(values: list[float], q: float) -> str:
    return "-" if not values else f"{np.percentile(values, q):.2f}"


def summary(rows: list[dict]) -> tuple[str, str, bool]:
    """The table per vehicle and kind (reached, refused, other endings, collisions, hitch violations,
    cusps, planning time median / p95, refusal time max), the list of what did not reach its goal with
    the reason, the headline and the verdict: >= 98 % of each vehicle's cases reached, no collision, no
    hitch violation, every miss refused or ended with a reason."""
    lines = ["| vehicle | kind | cases | reached | refused (no_route) | other | collisions | hitch violations "
             "| cusps median / max | planning median / p95 [s] | refusal max [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault(_group(r), []).append(r)
    per_vehicle: dict[str, list[dict]] = {}
    for g in sorted(groups, key=lambda g: (g[0] != "paper", g[0], KINDS.index(g[1]) if g[1] in KINDS else 9)):
        sel = groups[g]
        per_vehicle.setdefault(g[0], []).extend(sel)
        ms = [r["metrics"] or {} for r in sel]
        reached = sum(r["success"] for r in sel)
        refused = [m for r, m in zip(sel, ms) if r["outcome"] == "no_route"]
        other = sum(r["outcome"] not in ("goal", "no_route") for r in sel)
        cusps = [m["cusps"] for m in ms if m.get("cusps") is not None]
        plan = [m["maneuver_time_s"] for m in ms if m.get("maneuver_time_s") is not None]
        refusal = [m["no_route_time_s"] for m in refused if m.get("no_route_time_s") is not None]
        violations = sum(bool(m) and m["max_abs_hitch_rad"] > m["hitch_limit_rad"] + 1e-3 for m in ms)
        lines.append(f"| {g[0]} | {g[1]} | {len(sel)} | {reached} ({100 * reached / len(sel):.1f} %) | {len(refused)} "
                     f"| {other} | {sum(m.get('collisions', 0) for m in ms)} | {violations} "
                     f"| {'-' if not cusps else f'{np.median(cusps):g} / {max(cusps)}'} "
                     f"| {_pct(plan, 50)} / {_pct(plan, 95)} | {'-' if not refusal else f'{max(refusal):.2f}'} |")
    misses = [r for r in rows if not r["success"]]
    text = "\n".join(lines)
    if misses:
        text += "\n\nNot reached:\n\n" + "\n".join(
            f"- {r['case']}: {r['outcome']}: " + str((r["metrics"] or {}).get("no_route") or (r["metrics"] or {}).get("stalled")
                                                    or r.get("detail") or "") for r in misses)
    ok = bool(rows)
    parts = []
    for v, sel in per_vehicle.items():
        ms = [r["metrics"] or {} for r in sel]
        reached = sum(r["success"] for r in sel)
        bad = sum(m.get("collisions", 0) for m in ms) + sum(
            bool(m) and m["max_abs_hitch_rad"] > m["hitch_limit_rad"] + 1e-3 for m in ms)
        ok = ok and reached >= 0.98 * len(sel) and bad == 0
        parts.append(f"{v} {reached}/{len(sel)}")
    plan_all = [(r["metrics"] or {}).get("maneuver_time_s") for r in rows]
    plan_all = [p for p in plan_all if p is not None]
    head = (f"{sum(r['success'] for r in rows)}/{len(rows)} reached ({', '.join(parts)}), "
            f"{sum((r['metrics'] or {}).get('collisions', 0) for r in rows)} collisions, planning median / p95 "
            f"{_pct(plan_all, 50)} / {_pct(plan_all, 95)} s")
    return text, head, ok
