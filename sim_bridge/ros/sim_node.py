"""The ``sim_bridge`` node: steps the PyBullet world and speaks ROS 2.

Publishes ``/clock``, ``points_raw``, ``imu_raw``, ``joint_states``, wheel odometry on ``odom``
(nav_msgs/Odometry) and as the ``odom -> base_link`` transform on ``/tf``,
``ground_truth/pose``, ``ground_truth/tractor_pose``, ``sim/collisions`` and its health on
``/diagnostics`` (1 Hz sim time); subscribes ``ctrl_raw`` (ackermann_msgs/AckermannDriveStamped: drive.speed = tractor
rear-axle speed [m/s, negative = reverse], drive.steering_angle = front steering angle [rad];
the steering PD and wheel velocity loops act at once, so the rate fields are not used). The world, the start pose, the obstacles, the
moving obstacles and the vehicle are parameters (``world``, ``start``, ``obstacles``, ``moving_obstacles``,
``vehicle.*``).

The node owns simulated time. In ``lockstep`` mode (the default when not real time) it
stops at every control tick until a command stamped at that tick arrives, so a run is
deterministic however fast the machine; a command older than ``cmd_timeout`` brakes.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Sequence

import numpy as np
import rclpy
from ackermann_msgs.msg import AckermannDriveStamped
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, TransformStamped
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, PointCloud2
from std_msgs.msg import Header, UInt32
from tf2_msgs.msg import TFMessage

from sim_bridge.geometry import load_world
from sim_bridge.lidar import LidarConfig
from tt_common.errors import ConfigError
from tt_common.movers import parse_movers_text
from tt_common.ros.qos import LATCHED
from rclpy.parameter import Parameter

from tt_common.ros.node import LeanNode, ParamError, declare, run_node
from tt_common.ros.params import declare_vehicle, obstacle_triples
from tt_common.ros.diagnostics import OK, WARN, Diagnostics
from tt_common.ros.lockstep import ScanAnswers, Withheld
from tt_common.topics import HELD_TOPIC, RESUME_TOPIC
from tt_common.ros.conversions import cloud_msg, pose_stamped, quat_from_yaw, seconds_of, stamp_of
from sim_bridge.odometry import WheelOdometry
from sim_bridge.world import PhysicsConfig, SimWorld



class SimBridge(LeanNode):
    def __init__(self, args: Sequence[str] | None = None, context=None):
        super().__init__("sim_bridge", context=context)
        # read once at start-up: every parameter is read-only, so `ros2 param set` is refused, not ignored
        d = lambda *a, **k: declare(self, *a, **k, read_only=True)  # noqa: E731
        vehicle = declare_vehicle(self)
        world_name = d("world", "yard", "the world: a name under config/worlds/ or a world YAML path")
        start = d("start", [0.0, 0.0, 0.0, 0.0], "start pose of the trailer axle [x, y, yaw, hitch] in the map "
                  "frame [m, m, rad, rad]; with N trailers the last one's axle and up to N hitch angles, front to "
                  "back (the hitches not given straight)")
        obstacles = d("obstacles", Parameter.Type.DOUBLE_ARRAY, "obstacle cylinders added to the world, flat "
                      "[x1, y1, radius1, x2, ...] [m]; unset = none")
        movers_text = d("moving_obstacles", "", "moving obstacle cylinders, YAML or JSON text: a list of "
                        "{x, y, radius, velocity: [vx, vy]} or {x, y, radius, waypoints: [[t, x, y], ...]} "
                        "(scenario format, times in sim seconds); empty = none")
        self.map_frame = d("map_frame", "map", "frame of the ground-truth poses")
        self.lidar_frame = d("lidar_frame", "velodyne", "frame id of points_raw")
        self.imu_frame = d("imu_frame", "imu_link", "frame id of imu_raw")
        self.odom_frame = d("odom_frame", "odom", "frame of the wheel odometry (REP 105)")
        self.base_frame = d("base_frame", "base_link", "the tractor's rear-axle frame, child of odom_frame")
        self.publish_tf = d("publish_tf", True, "publish odom -> base_link on /tf")
        if (not 3 <= len(start) <= vehicle.state_size or not all(math.isfinite(v) for v in start)
                or any(abs(h) >= math.pi / 2 for h in start[3:])):
            hitches = "hitch" if vehicle.n_trailers == 1 else f"up to {vehicle.n_trailers} hitches"
            raise ParamError(f"parameter 'start': expected finite [x, y, yaw, {hitches}] with |hitch| < pi/2, got "
                             f"{list(start)}")
        start = list(start) + [0.0] * (vehicle.state_size - len(start))
        obstacles = obstacle_triples(obstacles)
        try:
            movers = parse_movers_text(movers_text, "parameter 'moving_obstacles'")
        except ConfigError as exc:
            raise ParamError(str(exc)) from None
        self.realtime = d("realtime", False, "pace the simulation at wall-clock speed")
        self.lockstep = d("lockstep", True, "when not real time, wait at each control tick for its command")
        self.control_period = d("control_period", 0.2, "planner period the lockstep waits on [s]", low=0.01,
                                high=1.0)
        self.lockstep_timeout = d("lockstep_timeout", 2.0, "wall seconds to wait for a tick's command", low=0.01,
                                  high=60.0)
        self.sync_sensors = d("lockstep_sensors", True, "in lockstep, publish a scan only once localization and "
                              "perception have answered the previous one (lockstep/scan_done)")
        self.sensor_timeout = d("sensor_timeout", 0.3, "wall seconds to wait for a scan's consumers (a lost scan "
                                "is not answered)", low=0.01, high=60.0)
        self.startup_timeout = d("startup_timeout", 120.0, "wall seconds to wait for the first command", low=0.0,
                                 high=3600.0)
        self.startup_subscribers = d("startup_subscribers", 0, "before the first step, wait (at most "
                                     "startup_timeout) until ground_truth/pose has this many matched subscribers "
                                     "(an evaluation monitor that must not miss the start)", low=0, high=100)
        self.startup_scan_subscribers = d("startup_scan_subscribers", 0, "... and until points_raw has this many "
                                          "(a recorder that must not miss the first scans)", low=0, high=100)
        self.holds = sorted(d("hold_at", Parameter.Type.DOUBLE_ARRAY, "in lockstep, sim times [s] at which the "
                              "simulation stops before its scan, announces it on lockstep/held and waits for "
                              "lockstep/resume (tt-bringup kills and restarts a node there); unset = none") or [])
        self.step_period = d("step_period", 0.01, "sim step between publications [s]", low=0.001, high=0.1)
        physics_dt = d("physics_dt", 0.005, "fixed physics step [s]", low=1e-4, high=0.05)
        self.cmd_timeout = d("cmd_timeout", 0.5, "a command older than this (sim time) brakes [s]", low=0.01,
                             high=10.0)
        self.command_speed_max = d("command_speed_max", 20.0, "a command faster than this is rejected and the "
                                   "vehicle brakes (the planner's speed_max is at most 20) [m/s]", low=0.1, high=100.0)
        self.max_sim_time = d("max_sim_time", 0.0, "stop after this sim time, 0 = never [s]", low=0.0, high=1e6)
        self.announce_start = d("publish_initial_pose", True, "publish the start pose once on initialpose (as "
                                "RViz's 2D Pose Estimate does) when a localizer subscribes: the simulated stack "
                                "starts localized without RViz")
        seed = d("seed", 0, "seed of all sensor noise", low=0, high=2**31 - 1)
        gui = d("gui", False, "open the PyBullet GUI")
        self.lidar_backend = d("lidar.backend", "analytic", "analytic (NumPy) or pybullet (rayTestBatch)")
        if self.lidar_backend not in ("analytic", "pybullet"):
            raise ParamError(f"parameter 'lidar.backend': must be analytic or pybullet, got {self.lidar_backend!r}")
        lidar = LidarConfig(
            channels=d("lidar.channels", 16, "beams", low=1, high=128),
            resolution_deg=d("lidar.resolution_deg", 0.2, "azimuth step [deg]", low=0.01, high=10.0),
            max_range=d("lidar.max_range", 100.0, "[m]", low=1.0, high=300.0),
            rate_hz=d("lidar.rate_hz", 10.0, "scan rate [Hz]", low=0.1, high=50.0),
            range_noise=d("lidar.range_noise", 0.01, "range noise std [m]", low=0.0, high=1.0),
            dropout=d("lidar.dropout", 0.0, "return dropout probability", low=0.0, high=0.99))
        self.imu_rate = d("imu_rate_hz", 100.0, "IMU rate [Hz]", low=1.0, high=1000.0)
        self.state_rate = d("state_rate_hz", 20.0, "joint state and ground truth rate [Hz]", low=1.0, high=1000.0)
        self.clock_rate = d("clock_rate_hz", 10.0, "/clock rate [Hz]; control ticks are always published",
                            low=1.0, high=1000.0)
        physics = PhysicsConfig(
            physics_dt=physics_dt,
            friction=d("physics.friction", 1.0, "wheel-ground friction", low=0.05, high=5.0),
            steer_position_gain=d("pid.steer_position_gain", 0.5, "steering PD position gain", low=0.0, high=10.0),
            steer_velocity_gain=d("pid.steer_velocity_gain", 1.0, "steering PD velocity gain", low=0.0, high=10.0),
            steer_max_force=d("pid.steer_max_force", 2000.0, "steering torque limit [N m]", low=1.0, high=1e5),
            wheel_velocity_gain=d("pid.wheel_velocity_gain", 1.0, "wheel velocity gain", low=0.0, high=10.0),
            wheel_max_torque=d("pid.wheel_max_torque", 800.0, "drive torque limit [N m]", low=1.0, high=1e5))
        steps = self.step_period / physics_dt
        if abs(steps - round(steps)) > 1e-6:
            raise ParamError(f"parameter 'step_period': {self.step_period} is not a whole number of physics_dt "
                             f"{physics_dt}")
        world = load_world(world_name).with_obstacles(obstacles)
        self.sim = SimWorld(vehicle, world, physics, lidar, seed=seed, gui=gui, movers=movers)
        self.sim.reset(np.array(start, dtype=float))

        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_points = self.create_publisher(PointCloud2, "points_raw", qos_profile_sensor_data)
        self.pub_imu = self.create_publisher(Imu, "imu_raw", qos_profile_sensor_data)
        self.pub_joints = self.create_publisher(JointState, "joint_states", 10)
        self.pub_odom = self.create_publisher(Odometry, "odom", 10)
        self.pub_tf = self.create_publisher(TFMessage, "/tf", 100)
        self.odometry = WheelOdometry(vehicle.track_width)
        self.pub_gt = self.create_publisher(PoseStamped, "ground_truth/pose", 10)
        self.pub_gt_tractor = self.create_publisher(PoseStamped, "ground_truth/tractor_pose", 10)
        self.pub_collisions = self.create_publisher(UInt32, "sim/collisions", LATCHED)
        self.pub_initial = self.create_publisher(PoseWithCovarianceStamped, "initialpose", 10)
        self._start = start
        self.diagnostics = Diagnostics(self, "simulation", "pybullet")
        self.create_subscription(AckermannDriveStamped, "ctrl_raw", self._on_cmd, 10)
        self.answers = ScanAnswers(self)
        self.withheld = Withheld(self)     # a scan a fault relay dropped is not waited for (tt-bringup --fault)
        self.last_scan = None
        self.sensor_timeouts = 0
        self.last_cmd_stamp = -math.inf
        self.cmd_received = 0
        self.cmd_rejected = 0
        self.ticks_waited = 0
        self.wait_wall = 0.0
        self.tick_timeouts = 0
        self._last_reject_log = -math.inf
        self._steps = 0
        self._ticks_per_control = max(1, int(round(self.control_period / self.step_period)))
        self._wall_start = None
        self._published_collisions = -1
        self._executor = None
        self._last_out: dict = {}
        self.pub_held = self.create_publisher(Header, "/" + HELD_TOPIC, LATCHED)
        self.resumed = -math.inf
        self.create_subscription(Header, "/" + RESUME_TOPIC, lambda m: setattr(self, "resumed", max(
            self.resumed, seconds_of(m.stamp))), LATCHED)
        self.get_logger().info(f"world {world.name!r}: {len(world.cylinders)} cylinders, {len(world.boxes)} boxes; "
                               f"lidar {self.sim.lidar.n_rays} rays at {lidar.rate_hz} Hz ({self.lidar_backend})")

    # -- commands -------------------------------------------------------------------------
    def _on_cmd(self, msg: AckermannDriveStamped) -> None:
        speed, steer = msg.drive.speed, msg.drive.steering_angle
        if not (math.isfinite(speed) and math.isfinite(steer)) or abs(speed) > self.command_speed_max:
            self.cmd_rejected += 1
            if self.sim.time - self._last_reject_log > 1.0:
                self.get_logger().warn(f"/ctrl_raw rejected: speed {speed} (non-finite or beyond command_speed_max "
                                       f"{self.command_speed_max}) or non-finite steer {steer}; braking")
                self._last_reject_log = self.sim.time
            self.sim.set_command(0.0, self.sim.command[1], brake=True)
            return
        steer = max(-self.sim.body.steer_stop, min(self.sim.body.steer_stop, steer))
        self.sim.set_command(speed, steer, brake=False)
        self.last_cmd_stamp = seconds_of(msg.header.stamp)
        self.cmd_received += 1

    def _wait_for_sensors(self, executor) -> None:
        """Lockstep on the scan consumers: they have seen the last scan before the next goes out.

        A consumer that has never answered (not running, or not a lockstep consumer), or has not answered
        within ``sensor_timeout`` since it last did, is not waited for until it answers again; a scan a
        fault relay announced dropped is not waited for.
        """
        if self.last_scan is None:
            return
        t = self.last_scan
        lost = lambda: self.withheld.dropped("points_raw", t)  # noqa: E731
        for who in list(self.answers.newest):
            if not self._spin_until(executor, lambda: self.answers.has(who, t) or lost(), self.sensor_timeout):
                self.sensor_timeouts += 1
                # gone (killed, restarting): not waited for again until it answers a scan
                self.answers.forget(who)

    # -- main loop ------------------------------------------------------------------------
    def _announce_start(self) -> None:
        """The start pose on ``initialpose`` (the axle of the trailer carrying the lidar, the first, in the map
        frame), once a subscriber is matched."""
        if not self.announce_start or self.pub_initial.get_subscription_count() == 0:
            return
        x, y, yaw = self.sim.vehicle.axle_poses([float(v) for v in self._start])[1]
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = self.map_frame
        msg.header.stamp = stamp_of(self.sim.time)
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
        msg.pose.pose.orientation = quat_from_yaw(float(yaw))
        self.pub_initial.publish(msg)
        self.announce_start = False
        self.get_logger().info(f"start pose sent on {self.pub_initial.topic_name}: ({x:.2f}, {y:.2f}, {yaw:.3f})")

    def _publish(self, t: float) -> None:
        self._announce_start()
        sim = self.sim
        k = self._steps
        per = lambda rate: max(1, int(round(1.0 / (rate * self.step_period))))  # noqa: E731
        if k % per(self.clock_rate) == 0 or k % self._ticks_per_control == 0:
            clock = Clock()
            clock.clock = stamp_of(t)
            self._out(self.pub_clock, clock)
        if k % per(self.state_rate) == 0:
            state = sim.state()
            self._out(self.pub_gt, pose_stamped(self.map_frame, t, state[0], state[1], state[2]))
            axle, yaw1 = sim.tractor_pose()
            self._out(self.pub_gt_tractor, pose_stamped(self.map_frame, t, axle[0], axle[1], yaw1))
            names, pos, vel = sim.joint_states()
            js = JointState()
            js.header.stamp = stamp_of(t)
            js.name, js.position, js.velocity = names, pos, vel
            self._out(self.pub_joints, js)
            self._publish_odometry(t)
        if k % per(self.imu_rate) == 0:
            acc, gyro, quat = sim.imu(1.0 / self.imu_rate)
            imu = Imu()
            imu.header.stamp = stamp_of(t)
            imu.header.frame_id = self.imu_frame
            imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = quat
            imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = (float(g) for g in gyro)
            imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z = (float(a) for a in acc)
            p = sim.physics
            imu.angular_velocity_covariance[0::4] = [p.imu_gyro_noise ** 2] * 3
            imu.linear_acceleration_covariance[0::4] = [p.imu_accel_noise ** 2] * 3
            self._out(self.pub_imu, imu)
        if k % per(sim.lidar.config.rate_hz) == 0:
            cloud = cloud_msg(sim.scan(self.lidar_backend), self.lidar_frame, t)
            # the scan is cast first: in lockstep that overlaps the consumers' work on the last one
            if self._executor is not None and self.sync_sensors and self.lockstep and not self.realtime:
                self._wait_for_sensors(self._executor)
                if self.holds and self.holds[0] <= t + 0.5 * self.step_period:
                    self._hold(self._executor, self.holds.pop(0), t)
            self._out(self.pub_points, cloud)
            self.last_scan = t
        if sim.collision_events != self._published_collisions:
            self._out(self.pub_collisions, UInt32(data=sim.collision_events))
            self._published_collisions = sim.collision_events
        if k % per(1.0) == 0:
            self._publish_status(t)

    def _publish_odometry(self, t: float) -> None:
        o = self.odometry
        msg = Odometry()
        msg.header.stamp = stamp_of(t)
        msg.header.frame_id = self.odom_frame
        msg.child_frame_id = self.base_frame
        p = msg.pose.pose
        p.position.x, p.position.y = o.x, o.y
        p.orientation = quat_from_yaw(o.yaw)
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = o.speed, o.yaw_rate
        # planar odometry: x, y, yaw drift slowly; z, roll, pitch are not measured
        msg.pose.covariance[0::7] = [0.01, 0.01, 1e6, 1e6, 1e6, 0.01]
        msg.twist.covariance[0::7] = [0.01, 0.01, 1e6, 1e6, 1e6, 0.01]
        self._out(self.pub_odom, msg)
        if self.publish_tf:
            tf = TransformStamped(header=msg.header, child_frame_id=self.base_frame)
            tf.transform.translation.x, tf.transform.translation.y = o.x, o.y
            tf.transform.rotation = p.orientation
            self._out(self.pub_tf, TFMessage(transforms=[tf]))

    def _out(self, pub, msg) -> None:
        """Publish, and keep the message: while waiting for the first command the sim re-sends the last
        of each (the same scan, the same IMU sample), so how long the stack takes to start changes
        neither what the nodes see nor the noise streams after it."""
        pub.publish(msg)
        self._last_out[pub] = msg

    def real_time_factor(self) -> float:
        if self._wall_start is None:
            return 0.0
        wall = time.monotonic() - self._wall_start
        return self.sim.time / wall if wall > 0 else 0.0

    def _publish_status(self, t: float) -> None:
        values = {"sim_time": f"{t:.3f}", "real_time_factor": f"{self.real_time_factor():.3f}",
                  "collisions": str(self.sim.collision_events), "commands": str(self.cmd_received),
                  "commands_rejected": str(self.cmd_rejected), "tick_timeouts": str(self.tick_timeouts),
                  "sensor_timeouts": str(self.sensor_timeouts),
                  "braking": str(self.sim.braking)}
        level = WARN if self.sim.braking or self.sim.collision_events else OK
        message = "collision" if self.sim.collision_events else ("braking" if self.sim.braking else "running")
        self.diagnostics.update(t, level, message, values)

    def _hold(self, executor, at: float, t: float) -> None:
        """Stop before the scan of ``t`` (every consumer has answered the last one), say so on
        lockstep/held and wait for lockstep/resume of ``at``, re-sending the last messages meanwhile (a
        node started during the hold gets the last scan, and answers it, before the next goes out)."""
        self.get_logger().info(f"held at sim {t:.2f} s")
        self.pub_held.publish(Header(stamp=stamp_of(at)))
        if not self._spin_until(executor, lambda: self.resumed >= at - 1e-6, self.startup_timeout, republish=0.5):
            self.get_logger().warn(f"no lockstep/resume of the hold at {at:.2f} s within startup_timeout; going on")

    def _spin_until(self, executor, predicate, wall_timeout: float, republish: float | None = None) -> bool:
        deadline = time.monotonic() + wall_timeout
        next_pub = time.monotonic() + (republish or math.inf)
        while not predicate():
            if time.monotonic() > deadline or not rclpy.ok():
                return False
            executor.spin_once(timeout_sec=0.002)
            if republish and time.monotonic() > next_pub:
                for pub, msg in list(self._last_out.items()):
                    pub.publish(msg)
                self._announce_start()      # a localizer that subscribed since: the stack waits for it
                next_pub = time.monotonic() + republish
        return True

    def run(self, executor) -> None:
        sim = self.sim
        self._executor = executor
        self._publish(0.0)
        if self.startup_subscribers:
            self.get_logger().info(f"waiting for {self.startup_subscribers} subscriber(s) of ground_truth/pose")
            ready = lambda: (self.pub_gt.get_subscription_count() >= self.startup_subscribers  # noqa: E731
                             and self.pub_points.get_subscription_count() >= self.startup_scan_subscribers)
            if not self._spin_until(executor, ready, self.startup_timeout, republish=0.5):
                self.get_logger().warn("ground_truth/pose subscribers missing after startup_timeout; starting anyway")
        self.get_logger().info("waiting for the first /ctrl_raw")
        if not self._spin_until(executor, lambda: self.cmd_received > 0, self.startup_timeout, republish=0.5):
            self.get_logger().warn("no command before startup_timeout; starting anyway (braked)")
        self._wall_start = time.monotonic()
        while rclpy.ok():
            if self.max_sim_time and sim.time >= self.max_sim_time - 1e-9:
                self.get_logger().info(f"max_sim_time {self.max_sim_time} s reached")
                break
            k = self._steps
            if not self.realtime and self.lockstep and k % self._ticks_per_control == 0:
                tick = sim.time
                w0 = time.monotonic()
                ok = self._spin_until(executor, lambda: self.last_cmd_stamp >= tick - 1e-6, self.lockstep_timeout)
                self.wait_wall += time.monotonic() - w0
                self.ticks_waited += 1
                if not ok:
                    self.tick_timeouts += 1
            elif k % 5 == 0:   # commands come at the control rate: polling every 5 steps is plenty
                executor.spin_once(timeout_sec=0.0)
            if sim.time - self.last_cmd_stamp > self.cmd_timeout and not sim.braking:
                self.get_logger().warn(f"/ctrl_raw stale (last at {self.last_cmd_stamp:.2f} s): braking")
                sim.set_command(0.0, sim.command[1], brake=True)
            sim.step(self.step_period)
            self.odometry.update(*sim.rear_wheel_speeds(), self.step_period)
            self._steps += 1
            self._publish(sim.time)
            if self.realtime:
                ahead = sim.time - (time.monotonic() - self._wall_start)
                if ahead > 0:
                    executor.spin_once(timeout_sec=ahead)

    def shutdown(self) -> None:
        summary = (f"sim time {self.sim.time:.1f} s, real-time factor {self.real_time_factor():.2f}, "
                   f"collisions {self.sim.collision_events}; lockstep ticks {self.ticks_waited}, "
                   f"timeouts {self.tick_timeouts}, sensor timeouts {self.sensor_timeouts}, waiting {self.wait_wall:.1f} s wall")
        if self.context.ok():
            self.get_logger().info(summary)
        else:       # after a SIGINT the context is gone: a node logger would fail to publish to rosout
            print(f"[sim_bridge] {summary}", file=sys.stderr, flush=True)
        self.sim.close()


def main(argv: Sequence[str] | None = None) -> int:
    def run(node: SimBridge, executor) -> None:
        executor.add_node(node)
        node.run(executor)

    return run_node("sim_bridge", lambda args: SimBridge(args), argv, run=run)


if __name__ == "__main__":
    raise SystemExit(main())
