"""NDT mapping of a world, and the localization / detection figures of issue 4.

``tt-ndt-mapping`` builds ``config/maps/yard.pcd``; ``tt-localization-eval`` and
``tt-detection-eval`` print the measured figures beside their targets and exit 1 when a
target is missed. The vehicle is moved along the yard's lane loop (the route the
full-stack path-following scenarios drive) by placing it in the PyBullet world at each
scan pose, trailer yaw along the lane (forward) or against it (reverse), hitch at the
lane's steady-state value. No ROS: the nodes run the same functions.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from tt_common.errors import ConfigError
from nmpc_planner.model import steady_hitch
from nmpc_planner.path import ReferencePath, rounded_rectangle
from evaluation.scenario import load_scenario
from tt_common.vehicle import VehicleParams
from tt_common.resources import package_share
from perception.ndt import NdtConfig, NdtMatcher, build_map, load_map, save_map, se2, trailer_axle_pose, yaw_of
from perception.pipeline import PerceptionConfig, process_scan
from sim_bridge.geometry import World, load_world
from sim_bridge.lidar import LidarConfig, xyz
from sim_bridge.world import SimWorld

YARD_LOOP = (-2.0, -2.0, 42.0, 42.0, 8.0)
"""x0, y0, x1, y1, corner radius of the yard's lane loop [m]."""
DEFAULT_SCENARIO = "backward_obstacles"


def lane_waypoints(spacing: float = 0.5, gap: float = 6.0) -> np.ndarray:
    """The yard loop as waypoints, counter-clockwise from the middle of its bottom side, open by ``gap`` metres
    before closing (a closed path would end where it starts). ``config/waypoints/yard_loop.csv``."""
    pts = rounded_rectangle(*YARD_LOOP, spacing=spacing)
    return pts[:len(pts) - int(round(gap / spacing))]


def lane_states(vehicle: VehicleParams, direction: int, spacing: float) -> np.ndarray:
    """Planner states along the yard loop at ``spacing`` metres, driven forward (+1) or in reverse (-1)."""
    pts = rounded_rectangle(*YARD_LOOP, spacing=0.05)
    path = ReferencePath.from_waypoints(pts, points=len(pts))
    keep = np.unique(np.searchsorted(path.s, np.arange(0.0, path.length, spacing)))
    path = ReferencePath(path.points[keep], path.s[keep], path.heading[keep], path.curvature[keep])
    yaw = path.heading if direction > 0 else path.heading + math.pi
    hitch = np.array([steady_hitch(direction * k, vehicle) for k in path.curvature])
    states = np.column_stack([path.points, yaw, hitch])
    return states if direction > 0 else states[::-1]


def scans_along(sim: SimWorld, states: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """(sensor-frame xyz, true lidar pose) at each state."""
    for state in states:
        sim.reset_pose(state)
        pts = xyz(sim.scan())
        origin, rot = sim.lidar_pose()
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rot, origin
        yield pts, pose


def _sim(world: World, vehicle: VehicleParams, seed: int = 0) -> SimWorld:
    return SimWorld(vehicle, world, lidar=LidarConfig(), seed=seed)


def mapping_main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-ndt-mapping", description="NDT mapping of a world's static structures")
    parser.add_argument("--world", default="yard")
    parser.add_argument("--out", default=str(package_share("config", "maps") / "yard.pcd"))
    parser.add_argument("--spacing", type=float, default=1.0, help="metres between scans")
    parser.add_argument("--odometry-noise", type=float, default=0.02, help="relative odometry error (std)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        world = load_world(args.world)
        vehicle = VehicleParams.load()
    except ConfigError as exc:
        print(f"tt-ndt-mapping: error: {exc}", file=sys.stderr)
        return 2
    if args.spacing <= 0:
        print(f"tt-ndt-mapping: error: --spacing: must be > 0, got {args.spacing}", file=sys.stderr)
        return 2
    rng = np.random.default_rng(args.seed)
    sim = _sim(world, vehicle, args.seed)
    states = lane_states(vehicle, +1, args.spacing)
    truth: list[np.ndarray] = []

    def with_odometry():
        prev = None
        for pts, pose in scans_along(sim, states):
            truth.append(pose)
            if prev is None:
                yield pts, pose
            else:
                delta = np.linalg.inv(prev) @ pose
                noisy = delta.copy()
                noisy[:2, 3] *= 1.0 + rng.normal(0.0, args.odometry_noise)
                c, s = math.cos(rng.normal(0, math.radians(0.2))), math.sin(rng.normal(0, math.radians(0.2)))
                noisy[:2, :2] = np.array([[c, -s], [s, c]]) @ noisy[:2, :2]
                yield pts, noisy
            prev = pose

    t0 = time.perf_counter()
    cloud, poses = build_map(with_odometry(), NdtConfig(min_fitness=0.3, map_voxel=0.0), map_voxel=0.25)
    sim.close()
    err = np.array([np.linalg.norm(p[:2, 3] - t[:2, 3]) for p, t in zip(poses, truth)])
    save_map(cloud, args.out)
    print(json.dumps({"map": args.out, "points": len(cloud.points), "scans": len(poses),
                      "drift_rms_m": round(float(np.sqrt(np.mean(err ** 2))), 4),
                      "drift_max_m": round(float(err.max()), 4), "seconds": round(time.perf_counter() - t0, 1)}))
    return 0


def localization_figures(world: World, vehicle: VehicleParams, map_path: Path, direction: int,
                         spacing: float = 0.1, config: NdtConfig = NdtConfig()) -> dict:
    """Per-scan NDT matching along the lane loop against ground truth (trailer axle pose)."""
    sim = _sim(world, vehicle, seed=7 if direction > 0 else 8)
    matcher = NdtMatcher(load_map(map_path), config)
    states = lane_states(vehicle, direction, spacing)
    pos_err, yaw_err, latency, rejected = [], [], [], 0
    speed = 1.0    # m/s along the lane: scans at 10 Hz are `spacing` apart at this speed
    for k, (pts, truth) in enumerate(scans_along(sim, states)):
        t = k * spacing / speed
        if k == 0:
            guess = truth.copy()
            guess[:2, 3] += (0.3, -0.2)     # the initial pose as a user would click it
            matcher.initialise(guess, None)
        result = matcher.match(pts, t if k else None)
        latency.append(result.seconds)
        if not result.ok:
            rejected += 1
            continue
        x, y, yaw = trailer_axle_pose(result.transform, vehicle.trailer_length)
        tx, ty, tyaw = trailer_axle_pose(truth, vehicle.trailer_length)
        pos_err.append(math.hypot(x - tx, y - ty))
        yaw_err.append(abs(math.remainder(yaw - tyaw, 2 * math.pi)))
    sim.close()
    pos, yaw_e = np.array(pos_err), np.degrees(np.array(yaw_err))
    return {"direction": "forward" if direction > 0 else "reverse", "scans": len(latency), "rejected": rejected,
            "position_rmse_m": float(np.sqrt(np.mean(pos ** 2))), "position_max_m": float(pos.max()),
            "yaw_rmse_deg": float(np.sqrt(np.mean(yaw_e ** 2))), "yaw_max_deg": float(yaw_e.max()),
            "latency_median_ms": 1000 * float(np.median(latency)), "latency_p95_ms": 1000 * float(
                np.percentile(latency, 95))}


INITIAL_REGIONS = ((1.0, 0.1), (2.0, 0.35), (3.0, 0.5))
"""Half-widths (x and y [m], yaw [rad]) of the initial-pose errors drawn for the initialisation table:
a careful click, the search's default reach (``ndt.search_xy``, ``ndt.search_yaw``), and beyond it."""


def initialisation_figures(world: World, vehicle: VehicleParams, map_path: Path, poses: int = 60,
                           config: NdtConfig = NdtConfig(), seed: int = 5) -> list[dict]:
    """The first match after an initial pose with an error drawn uniformly within each of
    ``INITIAL_REGIONS``, at ``poses`` places spread along the lane loop (forward), from the initial
    pose alone and with the search: how often it lands on the vehicle (within 10 cm and 1 deg), on a
    wrong pose (accepted, further off: what a localizer must not do), or is refused."""
    sim = _sim(world, vehicle, seed=9)
    matcher = NdtMatcher(load_map(map_path), config)
    states = lane_states(vehicle, +1, 0.1)
    states = states[np.linspace(0, len(states) - 1, poses, endpoint=False).astype(int)]
    scans = list(scans_along(sim, states))
    sim.close()
    rng = np.random.default_rng(seed)
    rows = []
    for reach_xy, reach_yaw in INITIAL_REGIONS:
        errors = [(*rng.uniform(-reach_xy, reach_xy, 2), rng.uniform(-reach_yaw, reach_yaw)) for _ in scans]
        for search in (False, True):
            right = wrong = 0
            seconds = []
            for (pts, truth), (dx, dy, dyaw) in zip(scans, errors):
                guess = truth.copy()
                guess[:2, 3] += (dx, dy)
                guess[:3, :3] = truth[:3, :3] @ se2(0.0, 0.0, dyaw)[:3, :3]
                matcher.initialise(guess, None, search=search)
                result = matcher.match(pts, 0.0)
                seconds.append(result.seconds)
                if result.ok:
                    off = float(np.hypot(*(result.transform[:2, 3] - truth[:2, 3])))
                    dyaw_off = abs(math.remainder(yaw_of(result.transform) - yaw_of(truth), 2 * math.pi))
                    if off <= 0.10 and dyaw_off <= math.radians(1.0):
                        right += 1
                    else:
                        wrong += 1
            rows.append({"reach_xy_m": reach_xy, "reach_yaw_rad": reach_yaw, "search": search, "poses": len(scans),
                         "right": right, "wrong": wrong, "refused": len(scans) - right - wrong,
                         "median_ms": 1000 * float(np.median(seconds)),
                         "p95_ms": 1000 * float(np.percentile(seconds, 95))})
    return rows


def localization_main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-localization-eval", description="NDT localization accuracy on the "
                                     "yard loop, forward and in reverse, against ground truth")
    parser.add_argument("--map", default=str(package_share("config", "maps") / "yard.pcd"))
    parser.add_argument("--scenario", default=str(package_share("config", "scenarios", f"{DEFAULT_SCENARIO}.yaml")),
                        help="its obstacles are in the scene but not in the map")
    parser.add_argument("--spacing", type=float, default=0.1)
    parser.add_argument("--initial-poses", type=int, default=60, help="places along the loop for the "
                        "initialisation table")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/localization.md (make: docs/results)")
    args = parser.parse_args(argv)
    try:
        if args.spacing <= 0:
            raise ConfigError(f"--spacing: must be > 0, got {args.spacing}")
        if args.initial_poses < 1:
            raise ConfigError(f"--initial-poses: must be >= 1, got {args.initial_poses}")
        scenario = load_scenario(args.scenario)
        world = load_world(scenario.world).with_obstacles(scenario.obstacles)
        if not Path(args.map).is_file():
            raise ConfigError(f"--map: {args.map!r} does not exist (build it with tt-ndt-mapping)")
    except ConfigError as exc:
        print(f"tt-localization-eval: error: {exc}", file=sys.stderr)
        return 2
    rows = [localization_figures(world, scenario.vehicle, Path(args.map), d, args.spacing) for d in (+1, -1)]
    ok = True
    for row in rows:
        row["meets_targets"] = (row["position_rmse_m"] <= 0.05 and row["position_max_m"] <= 0.15
                                and row["yaw_rmse_deg"] <= 0.5 and row["latency_median_ms"] <= 50.0)
        ok &= row["meets_targets"]
        print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in row.items()}))
    starts = initialisation_figures(world, scenario.vehicle, Path(args.map), args.initial_poses)
    for row in starts:
        if row["search"]:       # targets: the search never accepts a wrong pose, finds >= 90 % within its reach
            within = row["reach_xy_m"] <= NdtConfig().search_xy and row["reach_yaw_rad"] <= NdtConfig().search_yaw
            row["meets_targets"] = row["wrong"] == 0 and (row["right"] >= 0.9 * row["poses"] or not within)
            ok &= row["meets_targets"]
        print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in row.items()}))
    if args.report:
        from evaluation.reports import write_report
        lines = ["| direction | scans | rejected | position RMSE / max [cm] | yaw RMSE / max [deg] | "
                 "latency median / p95 [ms] | meets targets |", "|---|---|---|---|---|---|---|"]
        for r in rows:
            lines.append(f"| {r['direction']} | {r['scans']} | {r['rejected']} | {100 * r['position_rmse_m']:.2f} / "
                         f"{100 * r['position_max_m']:.2f} | {r['yaw_rmse_deg']:.3f} / {r['yaw_max_deg']:.3f} | "
                         f"{r['latency_median_ms']:.1f} / {r['latency_p95_ms']:.1f} | "
                         f"{'yes' if r['meets_targets'] else 'NO'} |")
        head = ("NDT position RMSE " + " / ".join(f"{100 * r['position_rmse_m']:.2f}" for r in rows) +
                " cm (forward / reverse), max " + " / ".join(f"{100 * r['position_max_m']:.2f}" for r in rows) +
                " cm, match median " + " / ".join(f"{r['latency_median_ms']:.1f}" for r in rows) + " ms")
        write_report("localization", "NDT localization along the yard loop", "make localization", head,
                     f"A scan every {args.spacing} m along the lane loop, the vehicle placed at each pose in the "
                     f"PyBullet world, forward and reversing, with the obstacles of {Path(args.scenario).name} in "
                     "the scene but not in the map. Targets: RMSE <= 5 cm, max <= 15 cm, yaw RMSE <= 0.5 deg, "
                     "median latency <= 50 ms (the match alone).\n\n" + "\n".join(lines) + "\n\n"
                     + _initialisation_table(starts, args.scenario), Path(args.report))
    return 0 if ok else 1


def _initialisation_table(rows: list[dict], scenario: str) -> str:
    lines = [f"The first match after an initial pose with an error drawn uniformly within the reach, at "
             f"{rows[0]['poses']} places spread along the loop (forward, the same scene), from the initial pose "
             "alone (`ndt.search_xy: 0`, `ndt.search_yaw: 0`) and with the search of its neighbourhood (the "
             "node's default, +-2 m and +-0.35 rad). Right: within 10 cm and 1 deg of the truth; wrong: "
             "accepted but further off (a localizer must never do this); refused: no pose published, the "
             "next scan tries again. Targets (search): no wrong pose; within its reach >= 90 % right.", "",
             "| initial pose error within | first match | right | wrong | refused | time median / p95 [ms] | "
             "meets targets |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        meets = "-" if not r["search"] else ("yes" if r["meets_targets"] else "NO")
        lines.append(f"| +-{r['reach_xy_m']:g} m, +-{r['reach_yaw_rad']:g} rad | "
                     f"{'search' if r['search'] else 'initial pose alone'} | {r['right']} | {r['wrong']} | "
                     f"{r['refused']} | {r['median_ms']:.0f} / {r['p95_ms']:.0f} | {meets} |")
    return "\n".join(lines)


def detection_figures(world: World, vehicle: VehicleParams, direction: int, spacing: float = 0.5,
                      config: PerceptionConfig = PerceptionConfig(), within: float = 20.0) -> dict:
    sim = _sim(world, vehicle, seed=11)
    truth = world.obstacles
    seen = np.zeros(len(truth))
    visible = np.zeros(len(truth))
    centre_err, diam_err, false_pos, other, scans, latency = [], [], 0, 0, 0, []
    for pts, pose in scans_along(sim, lane_states(vehicle, direction, spacing)):
        t0 = time.perf_counter()
        out = process_scan(pts, pose, config)
        latency.append(time.perf_counter() - t0)
        scans += 1
        origin = pose[:3, 3]
        for det in out.detections:
            d = np.hypot(truth[:, 0] - det.x, truth[:, 1] - det.y) if len(truth) else np.array([np.inf])
            j = int(np.argmin(d))
            if d[j] > truth[j, 2] + 1.0 and not _is_structure(world, det):
                # no obstacle and no structure there: a cluster made of ground returns, or a phantom
                if det.height < 0.3:
                    false_pos += 1
                else:
                    other += 1
        for j, ob in enumerate(truth):
            if math.hypot(ob[0] - origin[0], ob[1] - origin[1]) - ob[2] > within:
                continue
            visible[j] += 1
            match = [det for det in out.detections if math.hypot(det.x - ob[0], det.y - ob[1]) < ob[2]]
            if match:
                best = min(match, key=lambda det: math.hypot(det.x - ob[0], det.y - ob[1]))
                seen[j] += 1
                centre_err.append(math.hypot(best.x - ob[0], best.y - ob[1]))
                diam_err.append(abs(2 * best.radius - 2 * ob[2]))
    sim.close()
    rate = seen / np.maximum(visible, 1)
    return {"direction": "forward" if direction > 0 else "reverse", "scans": scans,
            "min_detection_rate": float(rate[visible > 0].min()) if (visible > 0).any() else None,
            "centre_error_max_m": float(max(centre_err)) if centre_err else None,
            "centre_error_p95_m": float(np.percentile(centre_err, 95)) if centre_err else None,
            "diameter_error_max_m": float(max(diam_err)) if diam_err else None,
            "false_from_ground": false_pos, "unmatched_detections": other, "latency_median_ms": 1000 * float(np.median(latency))}


def _is_structure(world: World, det) -> bool:
    for c in world.cylinders:
        if c.kind != "obstacle" and math.hypot(c.x - det.x, c.y - det.y) < c.radius + 1.5:
            return True
    for b in world.boxes:
        cy, sy = math.cos(b.yaw), math.sin(b.yaw)
        dx, dy = det.x - b.x, det.y - b.y
        lx, ly = cy * dx + sy * dy, -sy * dx + cy * dy
        if abs(lx) < b.size[0] / 2 + 1.5 and abs(ly) < b.size[1] / 2 + 1.5:
            return True
    return False


def detection_main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-detection-eval", description="lidar obstacle detection figures "
                                     "on the yard loop with a scenario's obstacles")
    parser.add_argument("--scenario", default=str(package_share("config", "scenarios", f"{DEFAULT_SCENARIO}.yaml")))
    parser.add_argument("--spacing", type=float, default=0.5)
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/detection.md (make: docs/results)")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        world = load_world(scenario.world).with_obstacles(scenario.obstacles)
    except ConfigError as exc:
        print(f"tt-detection-eval: error: {exc}", file=sys.stderr)
        return 2
    ok = True
    rows = []
    for d in (+1, -1):
        row = detection_figures(world, scenario.vehicle, d, args.spacing)
        row["meets_targets"] = bool(row["min_detection_rate"] is not None and row["min_detection_rate"] >= 0.95
                                    and row["centre_error_max_m"] <= 0.2 and row["diameter_error_max_m"] <= 0.3
                                    and row["false_from_ground"] == 0)
        ok &= row["meets_targets"]
        rows.append(row)
        print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in row.items()}))
    if args.report:
        from evaluation.reports import write_report

        def cm(v):
            return "-" if v is None else f"{100 * v:.1f}"
        lines = ["| direction | scans | lowest per-obstacle detection rate within 20 m | centre error max / p95 [cm] "
                 "| diameter error max [cm] | clusters from the ground | latency median [ms] | meets targets |",
                 "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            rate = "-" if r["min_detection_rate"] is None else f"{100 * r['min_detection_rate']:.1f} %"
            lines.append(f"| {r['direction']} | {r['scans']} | {rate} | {cm(r['centre_error_max_m'])} / "
                         f"{cm(r['centre_error_p95_m'])} | {cm(r['diameter_error_max_m'])} | {r['false_from_ground']} "
                         f"| {r['latency_median_ms']:.1f} | {'yes' if r['meets_targets'] else 'NO'} |")
        head = ("lowest per-obstacle detection rate " + " / ".join(
            "-" if r["min_detection_rate"] is None else f"{100 * r['min_detection_rate']:.1f} %" for r in rows) +
            " (forward / reverse), centre error max " + " / ".join(cm(r["centre_error_max_m"]) for r in rows) +
            " cm, " + str(sum(r["false_from_ground"] for r in rows)) + " clusters from the ground")
        write_report("detection", "Lidar obstacle detection along the yard loop", "make detection", head,
                     f"A scan every {args.spacing} m along the lane loop, forward and reversing, with the obstacles of "
                     f"{Path(args.scenario).name}. Targets: >= 95 % of scans within 20 m, centre <= 0.2 m, "
                     "diameter <= 0.3 m, nothing from the ground.\n\n" + "\n".join(lines), Path(args.report))
    return 0 if ok else 1
