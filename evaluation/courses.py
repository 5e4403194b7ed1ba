"""Seeded random curved courses, as a driver meets them: path missions from on- and off-course starts.

A course is a road of clothoid pieces, its lengths in vehicle lengths (front axle to trailer axle,
16 m for the road semi-trailer, 6 m for the paper's vehicle): a straight lead of :data:`LEAD`, then
:data:`PIECES` pieces, each turning at a curvature drawn within +-``curvature_max`` (a third of
them straight) for :data:`PIECE` lengths, joined by curvature ramps of :data:`RAMP` per unit of
``curvature_max`` changed (so the course is smooth enough to follow, as a road is), then a
straight end of :data:`LEAD`. ``curvature_max`` is that of the steady turn at
``hitch_fraction`` of the hitch the OCP allows (``hitch_max - hitch_margin``), so every course is
within the vehicle's steady limits.

The start is the course's first pose (the trailer axle on it, the vehicle facing along it forward
or against it reversing, the hitch straight) moved by an offset drawn from the case's ``offset``:
``[lateral m, heading deg, hitch deg]``, each with a random sign (``[0, 0, 0]``: on course).
The goal is the course's end pose. :func:`course_case` returns the scenario mapping; the suites
under ``config/suites/`` run them through ``tt-batch``.
"""

from __future__ import annotations

import math

import numpy as np

from nmpc_planner.model import steady_curvature

LEAD = 0.6
"""Straight lead-in and lead-out of a course [vehicle lengths]."""
PIECES = 4
"""Turning or straight pieces between the leads."""
PIECE = (1.0, 2.5)
"""The range a piece's length is drawn from [vehicle lengths]."""
RAMP = 0.75
"""Length of a curvature ramp per unit of ``curvature_max`` changed [vehicle lengths]: a full swing
from the largest left turn to the largest right turn takes ``2 * RAMP``."""
SPACING = 0.1
"""Spacing of the course's points [m]."""


def course_points(seed: int, curvature_max: float, unit: float) -> np.ndarray:
    """The (K, 2) points of the seeded course, starting at (0, 0) heading +x [m]; ``unit``: the
    vehicle length [m]."""
    rng = np.random.default_rng([seed, 41])
    kappa = [0.0]
    lengths = [LEAD * unit]
    for _ in range(PIECES):
        target = 0.0 if rng.uniform() < 1.0 / 3.0 else float(rng.uniform(-1.0, 1.0)) * curvature_max
        ramp = RAMP * unit * abs(target - kappa[-1]) / curvature_max
        kappa += [target, target]
        lengths += [ramp, float(rng.uniform(*PIECE)) * unit]
    ramp = RAMP * unit * abs(kappa[-1]) / curvature_max
    kappa += [0.0, 0.0]
    lengths += [ramp, LEAD * unit]
    # curvature at the knots of a piecewise linear profile in arc length
    knots = np.concatenate([[0.0], np.cumsum(lengths)])
    values = np.array([kappa[0]] + kappa)
    s = np.arange(0.0, knots[-1] + SPACING / 2, SPACING)
    k = np.interp(s, knots, values)
    heading = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * SPACING)])
    mid = 0.5 * (heading[1:] + heading[:-1])
    xy = np.concatenate([[[0.0, 0.0]], np.cumsum(SPACING * np.column_stack([np.cos(mid), np.sin(mid)]), axis=0)])
    return xy


PRESET_SPEEDS = {"paper": 0.2, "yard_tractor": 1.5, "semi_trailer": 2.0}
"""The speed a course is driven at per preset [m/s] (steering-only, the caller's speed)."""
SWING_LIMIT = math.radians(45.0)
"""A course is failed when the trailer's direction of travel leaves the course's tangent by more [rad]."""


def course_case(seed: int, direction: str, offset: list[float], preset: str = "paper",
                speed: float | None = None, hitch_fraction: float = 0.6) -> dict:
    """A scenario mapping (the YAML structure) for one seeded course, driven by the vehicle preset
    ``preset`` (a name of :func:`evaluation.scenario.preset_file`: its dimensions and planner tuning;
    ``hitch_max`` and ``hitch_margin`` set the course's sharpest turn) at the steering-only ``speed``
    [m/s, > 0, signed by the direction; None: the preset's :data:`PRESET_SPEEDS`]."""
    from evaluation.scenario import preset_settings

    if direction not in ("forward", "backward"):
        raise ValueError(f"direction: forward or backward, got {direction!r}")
    vehicle, settings = preset_settings(preset)
    speed = PRESET_SPEEDS.get(preset, settings.speed_max) if speed is None else speed
    curvature_max = steady_curvature(hitch_fraction * (settings.hitch_max - settings.hitch_margin), vehicle)
    unit = vehicle.tractor_wheelbase + vehicle.hitch_offset + vehicle.trailer_length
    points = course_points(seed, curvature_max, unit)
    rng = np.random.default_rng([seed, 42, 1 if direction == "forward" else 2])
    lateral, heading_deg, hitch_deg = (float(v) * float(rng.choice([-1.0, 1.0])) for v in offset)
    d0 = points[1] - points[0]
    tangent = math.atan2(d0[1], d0[0])
    normal = np.array([-math.sin(tangent), math.cos(tangent)])
    start_xy = points[0] + lateral * normal
    yaw0 = tangent + (0.0 if direction == "forward" else math.pi) + math.radians(heading_deg)
    d1 = points[-1] - points[-2]
    end_yaw = math.atan2(d1[1], d1[0]) + (0.0 if direction == "forward" else math.pi)
    margin = 3.0 * (vehicle.tractor_length + vehicle.trailer_body_length)
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    tag = "on" if not any(offset) else "off" + "_".join(f"{abs(float(v)):g}" for v in offset)
    length = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
    return {
        "name": f"course_{seed:03d}_{preset}_{direction}_{tag}",
        "description": f"Random course {seed} ({length:.0f} m), {preset}, {direction} at {speed:g} m/s "
                       f"steering-only, start offset {offset} (m, deg, deg)",
        "direction": direction,
        "vehicle_params": preset,
        "limits": {"x_range": [round(float(lo[0]), 2), round(float(hi[0]), 2)],
                   "y_range": [round(float(lo[1]), 2), round(float(hi[1]), 2)]},
        "start": {"x": round(float(start_xy[0]), 4), "y": round(float(start_xy[1]), 4),
                  "yaw": round(math.remainder(yaw0, 2 * math.pi), 6), "hitch": round(math.radians(hitch_deg), 6)},
        "goal": {"x": round(float(points[-1, 0]), 4), "y": round(float(points[-1, 1]), 4),
                 "yaw": round(math.remainder(end_yaw, 2 * math.pi), 6), "tolerance": 0.15, "yaw_tolerance": 0.1},
        "path": {"type": "waypoints", "points": np.round(points[::5], 3).tolist()},
        "speed": float(speed),
        "max_time": round(2.0 * length / speed + 30.0, 1),
    }


def _stats(values: list[float], scale: float = 1.0, digits: int = 1) -> str:
    if not values:
        return "-"
    return (f"{np.median(values) * scale:.{digits}f} / {np.percentile(values, 95) * scale:.{digits}f} / "
            f"{max(values) * scale:.{digits}f}")


def passed(row: dict) -> bool:
    """Reached the end pose within its tolerances, no collision or hitch violation, and the trailer's
    direction of travel never more than :data:`SWING_LIMIT` off the course."""
    m = row.get("metrics") or {}
    return bool(row["success"] and (m.get("path_heading_max_error_rad") or 0.0) <= SWING_LIMIT)


def summary(rows: list[dict]) -> tuple[str, str, bool]:
    """The courses table per preset, direction and start offset, the cases that failed with the
    reason, the headline and the verdict (every group >= 95 % passed)."""
    lines = ["| preset | direction | speed [m/s] | start offset [m / deg / deg] | cases | passed | swung > 45 deg "
             "| heading off the course, median / p95 / max [deg] | final error, median / p95 / max [cm] "
             "| path error max, median / p95 / max [m] | control step median / p95 [ms] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        lab = r["labels"]
        groups.setdefault((lab["vehicle_params"], lab["direction"], lab["speed"], lab["offset"]), []).append(r)
    ok = True
    for key in sorted(groups):
        sel = groups[key]
        ms = [r["metrics"] or {} for r in sel]
        good = sum(passed(r) for r in sel)
        swung = sum((m.get("path_heading_max_error_rad") or 0.0) > SWING_LIMIT for m in ms)
        heading = [m["path_heading_max_error_rad"] for m in ms if m.get("path_heading_max_error_rad") is not None]
        final = [m["final_position_error_m"] for m in ms if m.get("outcome") == "goal"]
        path = [m["path_max_error_m"] for m in ms if m.get("path_max_error_m") is not None]
        step = [m["solve_time_ms"]["median"] for m in ms if m.get("solve_time_ms")]
        p95 = [m["solve_time_ms"]["p95"] for m in ms if m.get("solve_time_ms")]
        step_text = f"{np.median(step):.1f} / {np.median(p95):.1f}" if step else "-"
        lines.append(f"| {key[0]} | {key[1]} | {key[2]:g} | {key[3]} | {len(sel)} | {good} ({100 * good / len(sel):.0f} %) "
                     f"| {swung} | {_stats(heading, 180 / math.pi)} | {_stats(final, 100)} | {_stats(path, 1, 2)} "
                     f"| {step_text} |")
        ok = ok and good >= 0.95 * len(sel)
    failed = [r for r in rows if not passed(r)]
    text = "\n".join(lines)
    if failed:
        text += "\n\nNot passed:\n\n" + "\n".join(
            f"- {r['case']}: {r['outcome']}"
            + (f" ({(r['metrics'] or {}).get('missed') or (r['metrics'] or {}).get('stalled') or r.get('detail') or ''})"
               if r["outcome"] != "goal" else
               f" (heading {math.degrees((r['metrics'] or {}).get('path_heading_max_error_rad') or 0):.0f} deg off the course)")
            for r in failed)
    presets: dict[str, list[dict]] = {}
    for r in rows:
        presets.setdefault(r["labels"]["vehicle_params"], []).append(r)
    swung = sum((((r["metrics"] or {}).get("path_heading_max_error_rad") or 0.0) > SWING_LIMIT) for r in rows)
    head = (f"{sum(passed(r) for r in rows)}/{len(rows)} random courses passed ("
            + ", ".join(f"{p} {sum(passed(r) for r in sel)}/{len(sel)}" for p, sel in sorted(presets.items()))
            + f"), {swung} swung out by 45 deg, every group >= 95 %: {'yes' if ok else 'NO'}")
    return text, head, ok
