"""Perception algorithms on synthetic clouds with known answers."""

import math
from pathlib import Path

import numpy as np
import pytest

from perception.clustering import ClusterConfig, Detection, ObstacleTracker, detect_obstacles, euclidean_clusters, \
    fit_circle, is_straight
from perception.filters import crop_range, fit_plane_ransac, ground_by_height, ground_by_plane, remove_box, \
    voxel_downsample
from perception.ndt import NdtConfig, NdtMatcher, load_map, se2, set_threads, to_cloud, trailer_axle_pose, yaw_of
from perception.pipeline import process_scan
from sim_bridge.geometry import Box, Cylinder, World, cast_rays
from sim_bridge.lidar import Lidar, LidarConfig, xyz

RNG = np.random.default_rng(0)


def cylinder_arc(cx, cy, r, viewpoint, n=200, z=(0.2, 1.8), noise=0.01, rng=RNG):
    """Points on the half of a vertical cylinder that faces ``viewpoint``."""
    towards = math.atan2(viewpoint[1] - cy, viewpoint[0] - cx)
    ang = rng.uniform(towards - 1.2, towards + 1.2, n)
    rr = r + rng.normal(0, noise, n)
    return np.column_stack([cx + rr * np.cos(ang), cy + rr * np.sin(ang), rng.uniform(*z, n)])


def test_voxel_downsample_keeps_one_centroid_per_cell():
    pts = np.array([[0.01, 0.01, 0.01], [0.09, 0.09, 0.09], [1.05, 0.0, 0.0]])
    out = voxel_downsample(pts, 0.1)
    assert len(out) == 2
    assert any(np.allclose(p, [0.05, 0.05, 0.05]) for p in out)


def test_voxel_downsample_groups_exactly_when_the_voxels_outnumber_an_int64_key():
    # 2**32 voxels along y and z: one int64 key of (x, y, z) would wrap x's step to 0 and merge the
    # first two points; 4e6 voxels per axis at 5 cm over +-1e5 m are 6.4e19 voxels, past it too
    v = 2.0 ** -20
    span = 2.0 ** 12 - v
    wrap = np.array([[0.0, 0.0, 0.0], [v, 0.0, 0.0], [0.0, span, span]])
    corners = np.array([[-1e5, -1e5, -1e5], [1e5, 1e5, 1e5], [1e5, -1e5, 1e5], [-1e5, 1e5, -1e5]])
    for pts, voxel in ((wrap, v), (np.vstack([corners, corners + 0.01, corners + [0.0, 0.0, 0.07]]), 0.05)):
        out = voxel_downsample(pts, voxel)
        cells = {tuple(c) for c in np.floor(pts / voxel).astype(np.int64)}
        assert len(out) == len(cells)
        assert {tuple(c) for c in np.floor(out / voxel).astype(np.int64)} == cells


def test_crop_and_box_removal():
    pts = np.array([[0.5, 0, 0], [5, 0, 0], [50, 0, 0], [-2, 0.3, -1.0]])
    assert len(crop_range(pts, 1.0, 30.0)) == 2
    assert len(remove_box(pts, np.array([-5, -1, -2]), np.array([1, 1, 1]))) == 2


def test_euclidean_clustering_finds_separated_groups():
    a = RNG.normal([0, 0, 0], 0.1, (50, 3))
    b = RNG.normal([5, 0, 0], 0.1, (80, 3))
    c = RNG.normal([0, 6, 0], 0.1, (3, 3))          # too small: dropped
    clusters = euclidean_clusters(np.vstack([a, b, c]), ClusterConfig(tolerance=0.5, min_points=5))
    sizes = sorted(len(k) for k in clusters)
    assert sizes == [50, 80]


def test_circle_fit_recovers_centre_and_radius_from_the_visible_arc():
    for r in (0.15, 1.0, 2.5):
        pts = cylinder_arc(3.0, -2.0, r, viewpoint=(20.0, 0.0), noise=0.005)
        centre, radius = fit_circle(pts[:, :2], np.array([20.0, 0.0]))
        assert np.hypot(*(centre - [3.0, -2.0])) < 0.03 + 0.05 * r
        assert radius == pytest.approx(r, abs=0.03 + 0.05 * r)


def test_detect_obstacles_ignores_walls_and_big_structures():
    view = np.array([0.0, 0.0, 1.8])
    wall = np.column_stack([RNG.uniform(-3, 3, 300), np.full(300, 10.0), RNG.uniform(0, 2, 300)])
    building = np.column_stack([RNG.uniform(20, 35, 800), RNG.uniform(-5, 5, 800), RNG.uniform(0, 3, 800)])
    building = building[(np.abs(building[:, 0] - 20) < 0.1) | (np.abs(np.abs(building[:, 1]) - 5) < 0.1)]
    obstacle = cylinder_arc(8.0, -3.0, 1.0, view[:2])
    dets, structures = detect_obstacles(np.vstack([wall, building, obstacle]), view)
    assert len(dets) == 1 and structures >= 1
    assert math.hypot(dets[0].x - 8.0, dets[0].y + 3.0) < 0.1
    assert dets[0].radius == pytest.approx(1.0, abs=0.1)
    assert is_straight(wall[:, :2]) and not is_straight(obstacle[:, :2])


def test_ground_removal_on_a_sloped_plane():
    n = 4000
    xy = RNG.uniform(-20, 20, (n, 2))
    slope = math.radians(8.0)
    ground = np.column_stack([xy, -1.8 + math.tan(slope) * xy[:, 0] + RNG.normal(0, 0.01, n)])
    box = np.column_stack([RNG.uniform(4, 5, 300), RNG.uniform(-1, 1, 300), RNG.uniform(-1.0, 0.5, 300)])
    box[:, 2] += math.tan(slope) * box[:, 0]
    pts = np.vstack([ground, box])
    truth = np.concatenate([np.ones(n, bool), np.zeros(len(box), bool)])
    plane_mask = ground_by_plane(pts, 0.1, candidate_height=3.0, sensor_height=1.8)
    assert plane_mask[truth].mean() > 0.99 and plane_mask[~truth].mean() < 0.02
    normal, _ = fit_plane_ransac(ground, 0.05)
    assert math.acos(normal[2]) == pytest.approx(slope, abs=math.radians(0.3))
    # a flat-ground height threshold cannot handle the slope: why `plane` is the default
    height_mask = ground_by_height(pts, 1.8, 0.2)
    assert height_mask[truth].mean() < 0.8


def _scene_scan(pose):
    world = World("scene", cylinders=(Cylinder(6, 4, 0.3, 4), Cylinder(-5, -6, 1.0, 3), Cylinder(12, -3, 0.2, 5)),
                  boxes=(Box(0, 15, 0.0, (30, 0.4, 3)), Box(-14, 0, 0.0, (0.4, 30, 3)),
                         Box(9, 9, 0.5, (3, 5, 2.5)), Box(15, 2, 0.0, (0.4, 20, 3))))
    lidar = Lidar(LidarConfig(resolution_deg=0.4))
    rot, origin = pose[:3, :3], pose[:3, 3]
    dist, kind = cast_rays(world, origin, lidar.directions(rot), 100.0)
    return xyz(lidar.points(dist, kind))


def test_ndt_recovers_a_known_offset_on_a_synthetic_scene():
    truth = se2(1.0, 2.0, 0.3, 1.8)
    matcher = NdtMatcher(_scene_map(), NdtConfig())
    guess = truth @ se2(0.4, -0.3, math.radians(4.0))
    result = matcher.match(_scene_scan(truth), guess=guess)
    assert result.ok, result.reason
    assert np.linalg.norm(result.transform[:2, 3] - truth[:2, 3]) < 0.05
    assert abs(yaw_of(result.transform) - 0.3) < math.radians(0.5)


def _scene_map():
    map_pts = []
    for x, y, yaw in ((0, 0, 0), (3, 3, 1.0), (-3, 2, 2.0), (2, -4, -1.0)):
        pose = se2(x, y, yaw, 1.8)
        map_pts.append(_scene_scan(pose) @ pose[:3, :3].T + pose[:3, 3])
    return to_cloud(voxel_downsample(np.vstack(map_pts), 0.2))


@pytest.mark.parametrize("offset", [(-1.6, 1.2, -0.3), (1.5, 1.5, 0.3), (0.5, -1.8, -0.33)])
def test_ndt_search_finds_an_initial_pose_metres_and_degrees_off(offset):
    """Beyond NDT's basin (a match from the initial pose alone is rejected), the search of the
    initial pose's neighbourhood finds the pose; the next scan then tracks from it."""
    truth, map_cloud = se2(1.0, 2.0, 0.3, 1.8), _scene_map()
    scan = _scene_scan(truth)
    plain = NdtMatcher(map_cloud, NdtConfig())
    plain.initialise(truth @ se2(*offset), 0.0)
    assert not plain.match(scan, 0.1).ok
    plain.initialise(truth @ se2(*offset), 0.0, search=True)        # the default floor of a searched pose
    refused = plain.match(scan, 0.1)
    assert not refused.ok and refused.reason.startswith("fitness 0.77 < 0.8") and plain.searching, refused.reason
    # the map of four scans leaves parts of the scene out: the right pose fits at 0.77 here, so the
    # floor of a searched pose is set below that (the yard's right poses fit at 0.86 and more)
    matcher = NdtMatcher(map_cloud, NdtConfig(search_min_fitness=0.7))
    matcher.initialise(truth @ se2(*offset), 0.0, search=True)
    result = matcher.match(scan, 0.1)
    assert result.ok, result.reason
    assert result.searched == 17 * 17 * 15                 # +-2 m in 0.25 m steps, +-0.35 rad in 0.05
    assert np.linalg.norm(result.transform[:2, 3] - truth[:2, 3]) < 0.05
    assert abs(yaw_of(result.transform) - 0.3) < math.radians(0.5)
    moved = truth @ se2(0.1, 0.0, 0.0)
    again = matcher.match(_scene_scan(moved), 0.2)
    assert again.ok and again.searched == 0 and np.linalg.norm(again.transform[:2, 3] - moved[:2, 3]) < 0.05


@pytest.mark.parametrize("search_after", [0.0, 1.0])
def test_ndt_searches_again_after_a_second_without_a_match(search_after):
    """Tracked at 1 m/s, then no scan for 1.9 s while the vehicle stopped 0.1 m on: the constant-
    velocity prediction is 1.8 m past it, beyond NDT's basin. After ndt.search_after (1 s) without
    a match the next match searches around the prediction and finds the vehicle; without (0) the
    localizer does not get it back."""
    truth, map_cloud = se2(1.0, 2.0, 0.3, 1.8), _scene_map()
    matcher = NdtMatcher(map_cloud, NdtConfig(search_after=search_after, search_min_fitness=0.7))
    matcher.initialise(truth, None)
    for k in range(3):
        pose = truth @ se2(0.1 * k, 0.0, 0.0)
        assert matcher.match(_scene_scan(pose), 0.1 * k).ok
    stopped = truth @ se2(0.3, 0.0, 0.0)
    results = [matcher.match(_scene_scan(stopped), t) for t in (2.1, 2.2)]
    right = [r.ok and np.linalg.norm(r.transform[:2, 3] - stopped[:2, 3]) < 0.05 for r in results]
    if search_after:
        assert right == [True, True] and results[0].searched and not results[1].searched, [r.reason for r in results]
    else:
        assert not any(right) and not any(r.searched for r in results), [r.reason for r in results]


@pytest.mark.parametrize("search", [False, True])
def test_ndt_off_the_map_is_a_rejected_match_not_an_error(search):
    """A prediction at the edge of the map (a lost localizer's): open3d refuses a target too sparse
    for one NDT cell (it raised out of the localizer's callback and ended the node); the match is
    rejected instead."""
    truth, map_cloud = se2(1.0, 2.0, 0.3, 1.8), _scene_map()
    matcher = NdtMatcher(map_cloud, NdtConfig())
    matcher.initialise(se2(46.0, 2.0, 0.3, 1.8), 0.0, search=search)    # at the edge of the map: a few points
    result = matcher.match(_scene_scan(truth), 0.1)
    assert not result.ok and result.reason.startswith("fitness 0.00"), result.reason
    matcher.initialise(truth, 0.2)                  # and it localizes again from a good pose
    assert matcher.match(_scene_scan(truth), 0.3).ok


def test_ndt_search_refuses_a_scene_that_repeats_within_its_reach():
    """Posts every 2 m along a corridor: within the +-2 m search, poses 2 m apart fit alike, so the
    search refuses rather than pick one, and searches again on the next scan."""
    world = World("posts", cylinders=tuple(Cylinder(x, side * 4.0, 0.3, 3.0) for x in np.arange(-60, 61, 2.0)
                                           for side in (-1, 1)))
    lidar = Lidar(LidarConfig(resolution_deg=0.4))

    def scan_at(pose):
        dist, kind = cast_rays(world, pose[:3, 3], lidar.directions(pose[:3, :3]), 100.0)
        return xyz(lidar.points(dist, kind))
    poses = [se2(x, 0.0, 0.0, 1.8) for x in np.arange(-40.0, 41.0, 4.0)]
    map_cloud = to_cloud(voxel_downsample(np.vstack([scan_at(p) @ p[:3, :3].T + p[:3, 3] for p in poses]), 0.2))
    truth = se2(0.7, 0.3, 0.05, 1.8)
    matcher = NdtMatcher(map_cloud, NdtConfig())
    matcher.initialise(truth @ se2(0.3, 0.2, 0.05), 0.0, search=True)
    result = matcher.match(scan_at(truth), 0.1)
    assert not result.ok and result.reason.startswith("ambiguous"), result.reason
    assert matcher.searching


def test_ndt_converging_from_a_poor_initial_pose_does_not_take_the_jump_for_motion():
    """Started 1.2 m behind the vehicle on the yard lane, the first scan is rejected and the next
    matches walk in to it; the last jump is the initial pose's error, and taken as a velocity it sent
    the next guesses off again (errors back up to 3.7 m). Once converged, the localizer stays on."""
    from evaluation.perception_eval import scans_along
    from evaluation.scenario import load_scenario
    from sim_bridge.geometry import load_world
    from sim_bridge.world import SimWorld
    from tt_common.resources import package_share
    sc = load_scenario(Path(__file__).parent / "data" / "short_path.yaml")     # the yard and a post
    sim = SimWorld(sc.vehicle, load_world(sc.world).with_obstacles(sc.obstacles), lidar=LidarConfig(), seed=0)
    matcher = NdtMatcher(load_map(package_share("config", "maps", "yard.pcd")), NdtConfig())
    states = np.array([[1.2 + 0.1 * k, 0.0, 0.0, 0.0] for k in range(20)])   # 1 m/s, a scan every 0.1 s
    errors = []
    try:
        for k, (pts, truth) in enumerate(scans_along(sim, states)):
            if k == 0:
                start = truth.copy()
                start[0, 3] -= 1.2       # the initial pose: where the vehicle stood 1.2 s ago
                matcher.initialise(start, None)
            result = matcher.match(pts, 0.1 * k if k else None)
            errors.append(float(np.hypot(*(result.transform[:2, 3] - truth[:2, 3]))) if result.ok else math.inf)
    finally:
        sim.close()
    converged = next(k for k, e in enumerate(errors) if e < 0.05)
    assert converged < 12, errors
    assert max(errors[converged:]) < 0.05, errors


def test_ndt_on_one_thread_repeats_a_match_bit_for_bit():
    """open3d's parallel sums vary in the last bits from call to call (measured: 1 in 3 repeats of a
    yard scan on 2 cores); on one thread, the node default, the same scan gives the same pose."""
    truth = se2(1.0, 2.0, 0.3, 1.8)
    pose = se2(0, 0, 0, 1.8)
    map_cloud = to_cloud(voxel_downsample(_scene_scan(pose) @ pose[:3, :3].T + pose[:3, 3], 0.2))
    scan, guess = _scene_scan(truth), truth @ se2(0.3, -0.2, math.radians(3.0))
    set_threads(1)
    try:
        poses = {NdtMatcher(map_cloud, NdtConfig()).match(scan, guess=guess).transform.tobytes() for _ in range(8)}
    finally:
        set_threads(0)
    assert len(poses) == 1


def test_ndt_rejects_a_scan_that_does_not_fit():
    # the map holds one pole far away: almost no scan point falls in an NDT cell
    pose = se2(0, 0, 0, 1.8)
    scan = _scene_scan(pose)
    matcher = NdtMatcher(to_cloud(np.array([[30.0 + 0.5 * math.cos(a), 30.0 + 0.5 * math.sin(a), z]
                                            for a in np.linspace(0, 6, 200) for z in (0.5, 1.0)])))
    result = matcher.match(scan, guess=pose)
    assert not result.ok and "fitness" in result.reason


def test_trailer_axle_pose_from_the_kingpin_lidar():
    x, y, yaw = trailer_axle_pose(se2(10.0, 5.0, math.pi / 2, 1.8), 4.0)
    assert (x, y, yaw) == pytest.approx((10.0, 1.0, math.pi / 2))


def test_tracker_keeps_ids_stable_and_remembers_obstacles_out_of_range():
    tracker = ObstacleTracker(confirm=2)
    for k in range(4):
        jitter = 0.05 * (-1) ** k
        confirmed = tracker.update([Detection(10 + jitter, 0, 1.0, 50), Detection(0, 10 - jitter, 0.5, 30)],
                                   viewpoint=np.zeros(2), sensing_range=25.0)
    ids = {t.id: (round(t.x), round(t.y)) for t in confirmed}
    assert ids == {0: (10, 0), 1: (0, 10)}
    # the vehicle drives away: the obstacles leave the sensing range but stay on the map
    for _ in range(10):
        confirmed = tracker.update([], viewpoint=np.array([100.0, 0.0]), sensing_range=25.0)
    assert {t.id for t in confirmed} == {0, 1}
    # in range and not seen any more: dropped
    for _ in range(10):
        confirmed = tracker.update([], viewpoint=np.zeros(2), sensing_range=25.0)
    assert confirmed == []


def test_an_empty_scan_gives_no_obstacles_and_a_rejected_match():
    empty = np.zeros((0, 3))
    out = process_scan(empty, se2(0, 0, 0, 1.8))
    assert len(out.detections) == 0 and len(out.filtered) == 0
    matcher = NdtMatcher(to_cloud(np.array([[1.0, 2.0, 0.5], [1.5, 2.0, 0.5], [2.0, 2.5, 1.0]])))
    result = matcher.match(empty, guess=se2(0, 0, 0, 1.8))
    assert not result.ok and "points" in result.reason


def test_ndt_target_is_the_map_near_the_scan_placed_at_the_guess():
    grid = np.stack(np.meshgrid(np.arange(-100.0, 101.0, 0.5), np.arange(-100.0, 101.0, 0.5)), -1).reshape(-1, 2)
    map_pts = np.column_stack([grid, np.full(len(grid), 0.5)])
    matcher = NdtMatcher(to_cloud(map_pts), NdtConfig())
    scan = np.array([[5.0, 0.0, -1.0], [20.0, 3.0, 0.0], [-7.0, -12.0, 2.0]])   # sensor frame
    guess = se2(10.0, -4.0, 0.7)
    reach = 3.0
    target = np.asarray(matcher.target(guess, scan, reach).points)
    placed = scan[:, :2] @ guess[:2, :2].T + guess[:2, 3]
    gap = np.max(np.abs(map_pts[:, None, :2] - placed[None]), axis=2).min(axis=1)   # Chebyshev, to the nearest
    kept = np.max(np.abs(target[:, None, :2] - placed[None]), axis=2).min(axis=1)
    assert len(target) >= np.count_nonzero(gap <= reach)            # everything within reach is in
    assert np.max(kept) <= reach + 2.0 * matcher._index.cell          # and no far cells
    assert len(np.unique(target, axis=0)) == len(target)              # each map point once
    assert len(matcher.target(se2(500.0, 500.0, 0.0), scan, reach).points) == 0   # off the map: nothing


def test_a_map_of_two_sites_far_apart_costs_memory_in_its_points_and_finds_each_site():
    # two 20 m yards 180 km apart (corner to corner): a dense grid of 1 m cells would be 3e10 cells
    grid = np.stack(np.meshgrid(np.arange(0.0, 20.0, 0.5), np.arange(0.0, 20.0, 0.5)), -1).reshape(-1, 2)
    yard = np.column_stack([grid, np.full(len(grid), 0.5)])
    far = yard + [-9.0e4, -9.0e4, 0.0], yard + [8.9e4, 8.9e4, 0.0]
    matcher = NdtMatcher(to_cloud(np.vstack(far)), NdtConfig())
    assert len(matcher._index.keys) <= len(matcher._index.points)
    scan = np.array([[0.0, 0.0, -1.0], [3.0, 2.0, 0.0]])
    for site in far:
        centre = site[:, :2].mean(axis=0)
        target = np.asarray(matcher.target(se2(*centre, 0.0), scan, 3.0).points)
        placed = scan[:, :2] + centre
        gap = np.abs(target[:, None, :2] - placed[None]).max(axis=2).min(axis=1)   # Chebyshev, to the nearest
        assert len(target) and np.max(gap) <= 3.0 + 2.0 * matcher._index.cell      # this site's points only


@pytest.mark.parametrize("bad", [[np.nan, 0.0, 0.0], [2.0e5, 0.0, 0.0]])
def test_a_map_file_with_a_point_not_finite_or_off_the_map_frame_is_refused(tmp_path, bad):
    import open3d as o3d
    path = tmp_path / "site.pcd"
    o3d.io.write_point_cloud(str(path), to_cloud(np.vstack([RNG.uniform(0.0, 10.0, (50, 3)), [bad]])))
    with pytest.raises(ValueError, match="1 of its 51 points are not finite or lie beyond"):
        load_map(path)


def test_ndt_runs_one_pass_only_while_tracking():
    truth = se2(0.0, 0.0, 0.0, 1.8)
    scan = _scene_scan(truth)
    matcher = NdtMatcher(to_cloud(voxel_downsample(scan @ truth[:3, :3].T + truth[:3, 3], 0.2)),
                         NdtConfig(cells=(2.0, 1.0), tracking_gap=0.15, map_voxel=0.0))   # a one-scan map: keep it all
    matcher.initialise(truth @ se2(0.2, -0.1, 0.02), 0.0)          # a clicked initial pose: both passes
    passes = [matcher.match(scan, t).passes for t in (0.1, 0.2, 0.3, 0.6, 0.7)]
    assert passes == [2, 1, 1, 2, 1]                                  # 0.3 -> 0.6 is a gap: both again
    assert np.linalg.norm(matcher.last[:2, 3] - truth[:2, 3]) < 0.05
    matcher.initialise(truth, 0.7)                                   # re-initialised: both passes
    assert matcher.match(scan, 0.8).passes == 2


def test_clusters_found_before_the_pose_give_the_map_frame_detections():
    """perception clusters a scan in the sensor frame while NDT localizes it: the obstacles, once
    the pose is there, are those of clustering the same points in the map frame."""
    from perception.pipeline import PerceptionConfig, locate_obstacles, prepare_scan
    pose = se2(3.0, -2.0, 0.8, 1.8)
    scan = _scene_scan(pose)
    config = PerceptionConfig()
    prepared = prepare_scan(scan, config)
    early, _ = locate_obstacles(prepared, pose, config)
    in_map = prepared.no_ground @ pose[:3, :3].T + pose[:3, 3]
    late, _ = detect_obstacles(in_map, pose[:3, 3], config.cluster)
    assert len(early) >= 2
    rows = lambda dets: np.array([(d.x, d.y, d.radius, d.points) for d in dets])  # noqa: E731
    assert rows(early).shape == rows(late).shape
    assert np.allclose(rows(early), rows(late), rtol=0, atol=1e-9)
