"""The PyBullet world: URDF against the vehicle config, wheel PIDs, fidelity, lidar, IMU."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from conftest import ROOT
from nmpc_planner.model import make_plant, steady_hitch
from tt_common.vehicle import VehicleParams
from sim_bridge.geometry import Box, Cylinder, World, cast_rays, load_world
from sim_bridge.lidar import Lidar, LidarConfig, xyz
from tt_common.urdf_gen import BodyParams, vehicle_urdf
from sim_bridge.world import SimWorld, ackermann_angles

VEH = VehicleParams.load()


@pytest.fixture(scope="module")
def sim():
    world = SimWorld(VEH, World("empty"))
    yield world
    world.close()


def test_shipped_urdf_is_generated_from_the_vehicle_config():
    shipped = (ROOT / "urdf" / "tractor_trailer.urdf").read_text()
    assert shipped == vehicle_urdf(VEH), "urdf/tractor_trailer.urdf is stale: run tt-urdf"
    robot = ET.fromstring(shipped)
    joints = {j.get("name"): j for j in robot.findall("joint")}
    xyz_of = lambda name: [float(v) for v in joints[name].find("origin").get("xyz").split()]  # noqa: E731
    assert xyz_of("front_left_steer_joint") == pytest.approx([VEH.tractor_wheelbase, VEH.track_width / 2, 0.0])
    assert xyz_of("trailer_left_wheel_joint")[0] == pytest.approx(-VEH.trailer_length)
    assert xyz_of("hitch_joint")[0] == pytest.approx(-VEH.hitch_offset)
    assert xyz_of("velodyne_joint")[2] + VEH.wheel_radius == pytest.approx(VEH.lidar_height)
    stop = float(joints["hitch_joint"].find("limit").get("upper"))
    assert stop == pytest.approx(BodyParams().hitch_stop) and stop > 0.89


def test_urdf_follows_a_changed_vehicle():
    longer = VEH.replace_checked({"trailer_length": 6.0, "hitch_offset": 0.4})
    robot = ET.fromstring(vehicle_urdf(longer))
    origins = {j.get("name"): j.find("origin").get("xyz") for j in robot.findall("joint")}
    assert origins["trailer_left_wheel_joint"].startswith("-6 ")
    assert origins["hitch_joint"].startswith("-0.4 ")


def test_ackermann_split_satisfies_the_cot_relation():
    for steer in (0.1, 0.3, 0.5, -0.4):
        left, right = ackermann_angles(steer, VEH)
        inner, outer = (left, right) if steer > 0 else (right, left)
        assert abs(inner) > abs(steer) > abs(outer)
        cot = lambda a: 1.0 / math.tan(abs(a))  # noqa: E731
        assert cot(outer) == pytest.approx(cot(inner) + VEH.track_width / VEH.tractor_wheelbase, rel=1e-9)


def test_pid_tracks_steering_and_speed(sim):
    sim.reset(np.zeros(4))
    sim.set_command(0.5, 0.3)
    sim.step(3.0)
    names, pos, vel = sim.joint_states()
    j = dict(zip(names, pos))
    left, right = ackermann_angles(0.3, VEH)
    assert j["front_left_steer_joint"] == pytest.approx(left, abs=0.01)
    assert j["front_right_steer_joint"] == pytest.approx(right, abs=0.01)
    w = dict(zip(names, vel))
    mean_rear = 0.5 * (w["rear_left_wheel_joint"] + w["rear_right_wheel_joint"]) * VEH.wheel_radius
    assert mean_rear == pytest.approx(0.5, rel=0.02)


def _open_loop(sim, x0, controls, dt=0.2):
    sim.reset(np.asarray(x0, float))
    start = sim.state()
    plant = make_plant(VEH, dt)
    model = start.copy()
    travelled = 0.0
    for u in controls:
        sim.set_command(*u)
        sim.step(dt)
        model = plant(model, np.asarray(u, float))
        travelled += abs(u[0]) * dt
    return sim.state(), model, travelled


FIDELITY_BOUND = 0.02
"""PyBullet vs kinematic model: trailer position gap / distance travelled (README, issue 3)."""


def test_open_loop_fidelity_against_the_kinematic_model():
    # the same function prints the README's figures (tt-sim-bench)
    from evaluation.sim_bench import fidelity
    rows = {r["case"]: r for r in fidelity()}
    assert set(rows) == {"forward_turn", "reverse_turn", "reverse_s"}
    for row in rows.values():
        assert row["gap_percent"] < 100 * FIDELITY_BOUND, row
        assert row["travelled_m"] > 5.0


def test_steady_hitch_matches_closed_form_geometry(sim):
    steer = 0.3
    r1 = VEH.tractor_wheelbase / math.tan(steer)
    expected = steady_hitch(1.0 / math.sqrt(r1 ** 2 - VEH.trailer_length ** 2), VEH)
    final, _, _ = _open_loop(sim, [0, 0, 0, 0], [(0.3, steer)] * 400)
    # PyBullet's contact creep makes the tractor understeer by ~4 %, so the hitch settles
    # ~0.03 rad below the closed form (README, "Simulator fidelity")
    assert final[3] == pytest.approx(expected, abs=0.045)
    assert final[3] < expected


def test_hitch_stop_holds_a_jackknife(sim):
    sim.reset(np.zeros(4))
    sim.set_command(-0.5, 0.5)          # reversing with full lock folds the trailer
    sim.step(40.0)
    hitch = abs(sim.state()[3])
    assert 1.2 < hitch < BodyParams().hitch_stop + 0.05


def test_lidar_ranges_to_a_known_wall_with_both_backends():
    wall = World("wall", boxes=(Box(10.0, 0.0, 0.0, (0.4, 30.0, 3.0)),))
    sim = SimWorld(VEH, wall, lidar=LidarConfig(range_noise=0.0))
    try:
        sim.reset(np.zeros(4))
        origin, rot = sim.lidar_pose()
        dirs = sim.lidar.directions(rot)
        low_beam = np.abs(np.degrees(np.arcsin(dirs[:, 2])) + 1.0) < 0.01   # a VLP-16 has no 0 deg beam
        forward = low_beam & (np.abs(np.arctan2(dirs[:, 1], dirs[:, 0])) < 1e-3)
        assert forward.sum() == 1
        expect = (10.0 - 0.2 - origin[0]) / dirs[forward][0, 0]
        d_analytic, _ = cast_rays(wall, origin, dirs, 100.0)
        d_bullet, _ = sim.raycast(origin, dirs)
        assert d_analytic[forward][0] == pytest.approx(expect, abs=1e-6)
        assert d_bullet[forward][0] == pytest.approx(expect, abs=2e-3)
        both = np.isfinite(d_analytic) & np.isfinite(d_bullet)
        assert np.isfinite(d_analytic).sum() == pytest.approx(np.isfinite(d_bullet).sum(), rel=0.01)
        assert np.percentile(np.abs(d_analytic[both] - d_bullet[both]), 99) < 0.01
    finally:
        sim.close()



def test_ray_culling_changes_no_range():
    """The analytic caster tests an object only with the rays in its azimuth span (a box: its
    footprint's corners) that do not climb above it first: the ranges equal testing every ray
    against every object. Long walls, a sensor inside a wall's bounding circle and beside a box."""
    from sim_bridge.geometry import _ray_box, _ray_cylinder
    world = World("culling", cylinders=(Cylinder(6.0, 2.0, 0.5, 2.0, "obstacle"), Cylinder(-20.0, 5.0, 3.0, 8.0)),
                  boxes=(Box(0.0, 15.0, 0.1, (60.0, 0.4, 3.0)), Box(25.0, 0.0, 1.2, (0.5, 40.0, 6.0)),
                         Box(-8.0, -6.0, 0.7, (4.0, 3.0, 1.0))))
    dirs = Lidar(LidarConfig()).directions()
    rng = np.random.default_rng(4)
    for origin in [np.array([0.0, 14.0, 1.8]), np.array([-8.0, -3.4, 0.5]), np.array([-8.0, -6.0, 2.0]),
                   *(np.array([*rng.uniform(-30, 30, 2), rng.uniform(0.3, 4.0)]) for _ in range(8))]:
        yaw = rng.uniform(-math.pi, math.pi)
        rot = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
        d = dirs @ rot.T
        dist, kind = cast_rays(world, origin, d, 100.0)
        ref = np.full(len(d), np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            tg = -origin[2] / d[:, 2]
        ref[(d[:, 2] < 0) & (tg <= 100.0)] = tg[(d[:, 2] < 0) & (tg <= 100.0)]
        for obj in (*world.cylinders, *world.boxes):
            t = _ray_cylinder(origin, d, obj) if isinstance(obj, Cylinder) else _ray_box(origin, d, obj)
            ref = np.minimum(ref, np.where(t <= 100.0, t, np.inf))
        assert np.array_equal(np.isfinite(dist), np.isfinite(ref)), origin
        assert np.allclose(dist[np.isfinite(dist)], ref[np.isfinite(ref)], rtol=0, atol=1e-9), origin

@pytest.mark.parametrize("backend", ["analytic", "pybullet"])
def test_lidar_sees_no_point_on_the_own_vehicle(backend):
    sim = SimWorld(VEH, World("empty", cylinders=(Cylinder(8.0, 3.0, 1.0, 2.0, "obstacle"),)))
    try:
        sim.reset(np.array([0.0, 0.0, 0.3, 0.4]))
        pts = sim.scan(backend)
        origin, rot = sim.lidar_pose()
        world_pts = xyz(pts) @ rot.T + origin
        above_ground = world_pts[world_pts[:, 2] > 0.05]
        tractor, trailer = VEH.rectangles(sim.state())
        for rect in (tractor, trailer):
            lo, hi = rect.min(axis=0) - 0.05, rect.max(axis=0) + 0.05
            inside = np.all((above_ground[:, :2] > lo) & (above_ground[:, :2] < hi), axis=1)
            assert not inside.any()
        # the obstacle is seen where it is
        obstacle = above_ground[np.hypot(above_ground[:, 0] - 8.0, above_ground[:, 1] - 3.0) < 1.2]
        assert len(obstacle) > 50
        assert np.median(np.hypot(obstacle[:, 0] - 8.0, obstacle[:, 1] - 3.0)) == pytest.approx(1.0, abs=0.03)
    finally:
        sim.close()


def test_lidar_pattern_is_a_vlp16():
    lidar = Lidar(LidarConfig())
    assert lidar.n_rays == 16 * 1800
    elev = np.degrees(np.arcsin(lidar.directions()[:, 2]))
    assert elev.min() == pytest.approx(-15.0) and elev.max() == pytest.approx(15.0)
    dist = np.full(lidar.n_rays, 10.0)
    pts = lidar.points(dist, np.full(lidar.n_rays, 2, dtype=np.uint8))
    assert set(np.unique(pts["ring"])) == set(range(16))
    assert np.hypot(np.hypot(pts["x"], pts["y"]), pts["z"]) == pytest.approx(10.0, abs=0.06)
    dropped = Lidar(LidarConfig(dropout=0.5), seed=3).points(dist, np.full(lidar.n_rays, 2, dtype=np.uint8))
    assert 0.45 < len(dropped) / lidar.n_rays < 0.55


def test_imu_reads_gravity_at_rest_and_the_yaw_rate_in_a_turn(sim):
    sim.reset(np.zeros(4))
    sim.step(0.5)
    sim.imu(0.01)
    sim.step(0.01)
    acc, gyro, _ = sim.imu(0.01)
    assert acc[2] == pytest.approx(9.81, abs=0.2)
    assert np.abs(gyro).max() < 0.02
    sim.set_command(0.5, 0.3)
    sim.step(20.0)
    sim.imu(0.01)
    sim.step(0.01)
    _, gyro, _ = sim.imu(0.01)
    assert gyro[2] == pytest.approx(0.5 * math.tan(0.3) / VEH.tractor_wheelbase, rel=0.1)


def test_yard_world_loads_and_leaves_the_mission_area_free():
    yard = load_world("yard")
    assert len(yard.boxes) >= 4 and len(yard.cylinders) >= 4
    for obj in (*yard.cylinders, *yard.boxes):
        inside = -5.0 + obj.bound_radius < obj.x < 45.0 - obj.bound_radius and \
            -5.0 + obj.bound_radius < obj.y < 45.0 - obj.bound_radius
        assert not inside, obj
