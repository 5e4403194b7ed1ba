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
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Path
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
    yield node
    node.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _sane(node) -> None:
    assert node.pose is None or all(math.isfinite(v) for v in node.pose)
    assert node.hitch is None or all(math.isfinite(v) for v in node.hitch)
    assert np.all(np.isfinite(node.obstacles)) and np.all(node.obstacles[:, 2] > 0)
    if node.path_msg is not None:
        assert np.all(np.isfinite(node.path_msg.points)) and len(node.path_msg.points) >= 2
    if node.goal_msg is not None:
        assert all(math.isfinite(v) for v in (node.goal_msg.x, node.goal_msg.y, node.goal_msg.yaw))


@FAST
@given(st.tuples(any_float, any_float, any_float), st.sampled_from(["map", "odom", ""]), any_float)
def test_planner_pose_and_goal_handlers_keep_only_finite_map_poses(planner, xyyaw, frame, stamp):
    t = stamp if math.isfinite(stamp) and 0 <= stamp < 1e9 else 1.0
    msg = pose_stamped("map", t, 0.0, 0.0, 0.0)
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y = xyyaw[0], xyyaw[1]
    planner._on_pose(msg)
    planner._on_goal(msg)
    _sane(planner)


@FAST
@given(st.lists(st.tuples(any_float, any_float), max_size=30), st.sampled_from(["map", "odom"]), st.booleans())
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
    planner._on_obstacles(markers)
    js = JointState(name=names, position=positions)
    js.header.stamp = stamp_of(stamp if math.isfinite(stamp) and 0 <= stamp < 1e9 else 0.0)
    planner._on_joints(js)
    _sane(planner)


def test_planner_sends_no_motion_from_invalid_data_alone(planner):
    # whatever the fuzzing above stored, a tick without a fresh valid pose commands no speed
    sent = []
    planner._send = lambda t, v, steer, predicted: sent.append(v)
    planner.pose = None
    planner._tick(1e6)
    assert all(v == 0.0 for v in sent)
