"""Property-based tests (hypothesis): random and malformed inputs never crash a loader or a node's
message handler, and never turn into motion.

Example counts per test are ``max_examples``; ``pytest test/test_fuzz.py --hypothesis-show-statistics``
prints what each ran.
"""

from __future__ import annotations

import array
import copy
import math

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Path
from rclpy.lifecycle import TransitionCallbackReturn
from sensor_msgs.msg import JointState, PointCloud2, PointField
from visualization_msgs.msg import Marker, MarkerArray

from conftest import ROOT
from evaluation.scenario import parse_scenario
from tt_common.errors import ConfigError
from tt_common.ros.conversions import cloud_xyz, obstacles_from_markers, pose_stamped, pose_xy_yaw, stamp_of

GOAL = yaml.safe_load((ROOT / "test" / "data" / "short_goal.yaml").read_text())
FAST = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

any_float = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e308, -1e308]))
any_value = st.one_of(any_float, st.integers(-10**12, 10**12), st.text(max_size=5), st.booleans(), st.none(),
                      st.lists(st.floats(allow_nan=True), max_size=3))


# -- the scenario loader -------------------------------------------------------------------------

@st.composite
def mutated_scenarios(draw):
    data = copy.deepcopy(GOAL)
    for _ in range(draw(st.integers(1, 4))):
        section = draw(st.sampled_from(["start", "goal", "limits", "planner", "obstacles", "top"]))
        if section == "obstacles":
            data["obstacles"].append({k: draw(any_value) for k in draw(st.sets(st.sampled_from(["x", "y", "radius",
                                                                                                 "z"])))})
        elif section == "top":
            data[draw(st.sampled_from(["max_time", "direction", "name", "world", "path"]))] = draw(any_value)
        else:
            key = draw(st.sampled_from({"start": ["x", "y", "yaw", "hitch"], "goal": ["x", "y", "yaw", "tolerance"],
                                        "limits": ["speed_max", "hitch_max", "x_range"],
                                        "planner": ["horizon", "dt", "solver", "max_obstacles"]}[section]))
            data[section][key] = draw(any_value)
    return data


@FAST
@given(mutated_scenarios())
def test_the_scenario_loader_raises_only_config_errors(data):
    try:
        sc = parse_scenario(data)
    except ConfigError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert np.all(np.isfinite(sc.start)) and np.all(np.isfinite(sc.obstacles))
    assert 2 <= sc.settings.horizon <= 1000


# -- conversions ---------------------------------------------------------------------------------

@st.composite
def clouds(draw):
    msg = PointCloud2()
    names = draw(st.lists(st.sampled_from(["x", "y", "z", "intensity", "ring"]), max_size=5))
    msg.fields = [PointField(name=n, offset=draw(st.integers(0, 40)),
                             datatype=draw(st.sampled_from([PointField.FLOAT32, PointField.FLOAT64, PointField.UINT16])),
                             count=1) for n in names]
    msg.point_step = draw(st.integers(0, 48))
    msg.height = draw(st.integers(0, 3))
    msg.width = draw(st.one_of(st.integers(0, 200), st.just(1_000_000), st.just(2**31)))
    msg.is_bigendian = draw(st.booleans())
    size = draw(st.integers(0, 2000))
    values = draw(st.lists(any_float, min_size=0, max_size=size // 4))
    raw = np.array(values, dtype=np.float32).tobytes() + bytes(max(0, size - 4 * len(values)))
    msg.data = array.array("B", raw)
    return msg


@FAST
@given(clouds())
def test_cloud_xyz_gives_finite_points_or_a_value_error(msg):
    try:
        xyz = cloud_xyz(msg, max_points=500_000)
    except ValueError:
        return
    assert xyz.ndim == 2 and xyz.shape[1] == 3 and np.all(np.isfinite(xyz))
    assert len(xyz) <= msg.width * msg.height <= 500_000


def test_a_million_point_cloud_is_refused_before_any_work():
    msg = PointCloud2(height=1, width=1_000_000, point_step=16, is_bigendian=False)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate("xyz")]
    msg.data = array.array("B", bytes(16 * 1_000_000))
    with pytest.raises(ValueError, match="more than max_points"):
        cloud_xyz(msg, max_points=500_000)


@st.composite
def marker_arrays(draw):
    out = MarkerArray()
    for _ in range(draw(st.integers(0, 6))):
        m = Marker(type=draw(st.sampled_from([Marker.CYLINDER, Marker.CUBE, Marker.TEXT_VIEW_FACING])),
                   action=draw(st.sampled_from([Marker.ADD, Marker.DELETE, Marker.DELETEALL])))
        m.header.frame_id = draw(st.sampled_from(["map", "odom", ""]))
        m.pose.position.x, m.pose.position.y = draw(any_float), draw(any_float)
        m.scale.x, m.scale.y = draw(any_float), draw(any_float)
        out.markers.append(m)
    return out


@FAST
@given(marker_arrays())
def test_obstacle_markers_give_finite_positive_circles_or_none(msg):
    obs = obstacles_from_markers(msg)
    if obs is not None:
        assert obs.shape[1] == 3 and np.all(np.isfinite(obs)) and np.all(obs[:, 2] > 0)


@FAST
@given(st.tuples(any_float, any_float, any_float, any_float, any_float, any_float, any_float))
def test_poses_give_finite_values_or_none(values):
    msg = PoseStamped()
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = values
    pose = pose_xy_yaw(msg)
    assert pose is None or all(math.isfinite(v) for v in pose)


# -- the planner node's handlers, in process -----------------------------------------------------

@pytest.fixture(scope="module")
def planner(tmp_path_factory):
    import rclpy
    from rclpy.context import Context

    from nmpc_planner.ros.planner_node import NmpcPlannerNode
    from rostest import domain_id, node_args
    args = node_args("nmpc_planner", ROOT / "test" / "data" / "short_goal.yaml", tmp_path_factory.mktemp("fuzz"))
    context = Context()
    rclpy.init(args=["nmpc_planner", "--ros-args", *args], context=context, domain_id=domain_id())
    node = NmpcPlannerNode(context=context)
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS, node.failure
    node.trigger_activate()
    yield node
    node.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _sane(node) -> None:
    inputs = node.inputs
    assert inputs.pose is None or all(math.isfinite(v) for v in inputs.pose)
    assert inputs.hitch is None or all(math.isfinite(v) for v in (inputs.hitch[0], *inputs.hitch[1]))   # (t, every hitch)
    assert np.all(np.isfinite(inputs.obstacles)) and np.all(inputs.obstacles[:, 2] > 0)
    if node.supervisor.path_msg is not None:
        assert np.all(np.isfinite(node.supervisor.path_msg.points)) and len(node.supervisor.path_msg.points) >= 2
    if node.supervisor.goal_msg is not None:
        assert all(math.isfinite(v) for v in (node.supervisor.goal_msg.x, node.supervisor.goal_msg.y, node.supervisor.goal_msg.yaw))


@FAST
@given(st.tuples(any_float, any_float, any_float), st.sampled_from(["map", "odom", ""]), any_float)
def test_planner_pose_and_goal_handlers_keep_only_finite_map_poses(planner, xyyaw, frame, stamp):
    t = stamp if math.isfinite(stamp) and 0 <= stamp < 1e9 else 1.0
    msg = pose_stamped("map", t, 0.0, 0.0, 0.0)
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y = xyyaw[0], xyyaw[1]
    planner.inputs.on_pose(msg)
    planner._on_goal(msg)
    _sane(planner)


@FAST
@given(st.lists(st.tuples(any_float, any_float), max_size=30), st.sampled_from(["map", "odom"]), st.booleans())
@example([(0.0, 0.0), (1e-6, 0.0)], "map", False)        # a micrometre long: its smoothing once hung the node
def test_planner_path_handler_keeps_only_finite_paths_of_two_distinct_points(planner, points, frame, duplicate):
    msg = Path()
    msg.header.frame_id = frame
    pts = points + points[-1:] * 3 if duplicate else points
    msg.poses = [pose_stamped(frame, 0.0, 0.0, 0.0, 0.0) for _ in pts]
    for pose, (x, y) in zip(msg.poses, pts):
        pose.pose.position.x, pose.pose.position.y = x, y
    planner._on_path(msg)
    _sane(planner)


@FAST
@given(marker_arrays(), st.lists(st.sampled_from(["hitch_joint", "wheel", ""]), max_size=3),
       st.lists(any_float, max_size=3), any_float)
def test_planner_obstacle_and_joint_handlers_keep_only_valid_values(planner, markers, names, positions, stamp):
    planner.inputs.on_obstacles(markers)
    js = JointState(name=names, position=positions)
    js.header.stamp = stamp_of(stamp if math.isfinite(stamp) and 0 <= stamp < 1e9 else 0.0)
    planner.inputs.on_joints(js)
    _sane(planner)


def test_planner_sends_no_motion_from_invalid_data_alone(planner):
    # whatever the fuzzing above stored, a tick without a fresh valid pose commands no speed
    sent = []
    planner._send = lambda t, v, steer, predicted: sent.append(v)
    planner.inputs.pose = None
    planner._tick(1e6)
    assert all(v == 0.0 for v in sent)


# -- the localizer's, perception's and the state publisher's handlers, in process ----------------

def _in_process(cls, node: str, tmp_path_factory, **overrides):
    import rclpy
    from rclpy.context import Context

    from rostest import domain_id, node_args
    args = node_args(node, ROOT / "test" / "data" / "short_goal.yaml", tmp_path_factory.mktemp(f"fuzz_{node}"),
                     **overrides)
    context = Context()
    rclpy.init(args=[node, "--ros-args", *args], context=context, domain_id=domain_id())
    made = cls(context=context)
    if hasattr(made, "trigger_configure"):        # a managed node: brought to active, as its autostart does
        assert made.trigger_configure() == TransitionCallbackReturn.SUCCESS, made.failure
        made.trigger_activate()
    return made, context


def _close(node, context) -> None:
    import rclpy
    node.destroy_node()
    rclpy.try_shutdown(context=context)


class _Published:
    """Stands in for a publisher: keeps what the handler would have sent."""

    def __init__(self):
        self.messages = []

    def publish(self, msg):
        self.messages.append(msg)

    def get_subscription_count(self):
        return 1


@pytest.fixture(scope="module")
def localizer(tmp_path_factory):
    from perception.ros.ndt_node import NdtLocalizer
    node, context = _in_process(NdtLocalizer, "ndt_localizer", tmp_path_factory)
    for name in ("pub_pose", "pub_lidar", "pub_tf", "pub_done", "pub_aligned"):
        setattr(node, name, _Published())
    yield node
    _close(node, context)


def _finite_pose_msgs(messages) -> bool:
    return all(pose_xy_yaw(m) is not None for m in messages if isinstance(m, PoseStamped))


@FAST
@given(clouds(), st.tuples(any_float, any_float, any_float), st.sampled_from(["map", "odom", ""]), any_float)
def test_localizer_handlers_never_raise_nor_publish_non_finite_poses(localizer, cloud, xyyaw, frame, stamp):
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    t = stamp if math.isfinite(stamp) and 0 <= stamp < 1e9 else 1.0
    init = PoseWithCovarianceStamped()
    init.header.frame_id = frame
    init.pose.pose.position.x, init.pose.pose.position.y = xyyaw[0], xyyaw[1]   # far off the map too
    init.pose.pose.orientation.z, init.pose.pose.orientation.w = math.sin(xyyaw[2] / 2) if math.isfinite(
        xyyaw[2]) else xyyaw[2], 1.0
    localizer._on_initialpose(init)
    odom = Odometry()
    odom.header.stamp = stamp_of(t)
    odom.pose.pose.position.x, odom.pose.pose.orientation.w = xyyaw[0], xyyaw[1]
    localizer._on_odom(odom)
    localizer._on_joints(JointState(name=["hitch_joint"], position=[xyyaw[2]]))
    cloud.header.stamp = stamp_of(t)
    localizer._on_scan(cloud)
    assert _finite_pose_msgs(localizer.pub_pose.messages + localizer.pub_lidar.messages)
    for tf_msg in localizer.pub_tf.messages:
        for tf in tf_msg.transforms:
            v = tf.transform.translation
            assert all(math.isfinite(c) for c in (v.x, v.y, v.z))
    assert all(np.all(np.isfinite(m)) for _, m in localizer.odom)
    assert all(math.isfinite(h) for _, h in localizer.hitch)


@pytest.fixture(scope="module")
def perceiver(tmp_path_factory):
    from perception.ros.perception_node import Perception
    node, context = _in_process(Perception, "perception", tmp_path_factory)
    for name in ("pub_filtered", "pub_no_ground", "pub_objects", "pub_done"):
        setattr(node, name, _Published())
    yield node
    _close(node, context)


@FAST
@given(clouds(), st.tuples(any_float, any_float, any_float, any_float), st.sampled_from(["map", "odom"]), any_float)
def test_perception_handlers_never_raise_nor_publish_bad_obstacles(perceiver, cloud, pose, frame, stamp):
    t = stamp if math.isfinite(stamp) and 0 <= stamp < 1e9 else 1.0
    msg = pose_stamped(frame, t, 0.0, 0.0, 0.0)
    msg.pose.position.x, msg.pose.position.y, msg.pose.orientation.z, msg.pose.orientation.w = pose
    perceiver._on_pose(msg)
    cloud.header.stamp = stamp_of(t)
    cloud.header.frame_id = "velodyne"
    perceiver._on_scan(cloud)
    for markers in perceiver.pub_objects.messages:
        assert obstacles_from_markers(markers) is not None
    assert all(np.all(np.isfinite(p)) for _, p in perceiver.poses)


@pytest.fixture(scope="module")
def frames_node(tmp_path_factory):
    from robot_state.ros.state_publisher_node import StatePublisher
    node, context = _in_process(StatePublisher, "state_publisher", tmp_path_factory)
    node.pub_tf = _Published()
    yield node
    _close(node, context)


@FAST
@given(st.lists(st.sampled_from(["hitch_joint", "front_left_steer_joint", "rear_left_wheel_joint", "nope", ""]),
                max_size=6), st.lists(any_float, max_size=6))
def test_state_publisher_publishes_only_finite_transforms_of_known_joints(frames_node, names, positions):
    before = len(frames_node.pub_tf.messages)
    frames_node._on_joints(JointState(name=names, position=positions))
    sent = frames_node.pub_tf.messages[before:]
    valid = len(names) == len(positions) and all(math.isfinite(p) for p in positions)
    assert bool(sent) == (valid and any(n in frames_node.moving for n in names))
    for msg in sent:
        for tf in msg.transforms:
            q, v = tf.transform.rotation, tf.transform.translation
            assert all(math.isfinite(c) for c in (q.x, q.y, q.z, q.w, v.x, v.y, v.z))
            assert tf.child_frame_id in frames_node.tree.links


def test_an_initial_pose_far_off_the_map_yields_no_pose_only_rejections(localizer):
    from geometry_msgs.msg import PoseWithCovarianceStamped

    from tt_common.ros.conversions import xyz_cloud_msg
    init = PoseWithCovarianceStamped()
    init.header.frame_id = "map"
    init.pose.pose.position.x = init.pose.pose.position.y = 1e4          # kilometres from the yard
    init.pose.pose.orientation.w = 1.0
    localizer._on_initialpose(init)
    assert localizer.initialised
    angles = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    ring = np.column_stack([20 * np.cos(angles), 20 * np.sin(angles), np.tile([-1.0, 0.0, 1.0, 2.0], 500)])
    before, answered = len(localizer.pub_pose.messages), len(localizer.pub_done.messages)
    rejected = localizer.rejected
    for k in range(3):
        localizer._on_scan(xyz_cloud_msg(ring, "velodyne", stamp_of(1e6 + k * 0.1)))
    assert len(localizer.pub_pose.messages) == before              # never a pose from nothing to match
    assert localizer.rejected == rejected + 3
    assert len(localizer.pub_done.messages) == answered + 3        # every scan answered all the same


# -- the simulator's command handler, in process --------------------------------------------------

@pytest.fixture(scope="module")
def simulator(tmp_path_factory):
    from sim_bridge.ros.sim_node import SimBridge
    node, context = _in_process(SimBridge, "sim_bridge", tmp_path_factory)
    yield node
    node.sim.close()
    _close(node, context)


@FAST
@given(any_float, any_float, any_float)
def test_simulator_commands_are_finite_within_the_limits_or_brake(simulator, speed, steer, stamp):
    """Whatever arrives on ctrl_raw, the wheels get a finite command: a non-finite speed or steering,
    or a speed beyond command_speed_max, brakes; a steering beyond the mechanical stop is held at it."""
    from ackermann_msgs.msg import AckermannDriveStamped
    msg = AckermannDriveStamped()
    msg.drive.speed, msg.drive.steering_angle = speed, steer
    if math.isfinite(stamp) and 0 <= stamp < 2 ** 31:
        msg.header.stamp = stamp_of(stamp)
    rejected = simulator.cmd_rejected
    simulator.sim.set_command(0.3, 0.1)
    simulator._on_cmd(msg)
    v, delta = simulator.sim.command
    assert math.isfinite(v) and math.isfinite(delta)
    assert abs(delta) <= simulator.sim.body.steer_stop
    bad = not (math.isfinite(speed) and math.isfinite(steer)) or abs(speed) > simulator.command_speed_max
    assert simulator.sim.braking == bad and (simulator.cmd_rejected == rejected + 1) == bad
    if bad:
        assert v == 0.0
    else:
        assert v == speed
