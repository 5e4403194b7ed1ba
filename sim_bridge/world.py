"""The PyBullet tractor-trailer world: URDF vehicle, wheel PID joints, static world, sensors.

No rclpy here: :class:`SimWorld` is stepped by the ``sim_bridge`` node, by the fidelity
tests and by the benchmark alike. Deterministic: a fixed physics step, a whole number of
physics steps per control step, seeded noise, DIRECT mode unless ``gui=True``.

Moving obstacles (:class:`tt_common.movers.MovingObstacle`) are kinematic cylinders: placed where
their script says at every physics step, seen by both lidar backends, pushed by nothing.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tempfile
from pathlib import Path

import numpy as np
import pybullet as pb
from tt_common.movers import circles_at
from tt_common.vehicle import VehicleParams
from sim_bridge.geometry import OBSTACLE_HEIGHT, Cylinder, World, cast_rays
from sim_bridge.lidar import Lidar, LidarConfig
from tt_common.urdf_gen import BodyParams, vehicle_urdf

VEHICLE_GROUP = 4
"""Collision group of the vehicle's links; lidar rays are cast with a mask that skips it."""
WORLD_GROUP = 1


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    physics_dt: float = 0.005
    """Fixed physics step [s]."""
    friction: float = 1.0
    """Lateral friction of wheels and ground."""
    steer_position_gain: float = 0.5
    steer_velocity_gain: float = 1.0
    steer_max_force: float = 2000.0
    """Steering joint PD (PyBullet POSITION_CONTROL) [N m]."""
    wheel_velocity_gain: float = 1.0
    wheel_max_torque: float = 800.0
    """Rear wheel velocity PID limit [N m]."""
    brake_torque: float = 1500.0
    """Torque holding the wheels at zero speed when braking [N m]."""
    imu_accel_noise: float = 0.02
    imu_gyro_noise: float = 0.002
    imu_accel_bias: float = 0.01
    imu_gyro_bias: float = 0.0005

    def __post_init__(self) -> None:
        if not 1e-4 <= self.physics_dt <= 0.05:
            raise ValueError(f"physics_dt: must be within [1e-4, 0.05] s, got {self.physics_dt}")
        for name in ("friction", "steer_max_force", "wheel_max_torque", "brake_torque"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")


def ackermann_angles(steer: float, vehicle: VehicleParams) -> tuple[float, float]:
    """Left and right front wheel angles for a bicycle steering angle.

    cot(phi_o) = cot(phi_i) + w / l, with w the track width and l the wheelbase.
    """
    t = math.tan(steer)
    half = vehicle.track_width / 2.0
    l1 = vehicle.tractor_wheelbase
    return math.atan(l1 * t / (l1 - half * t)), math.atan(l1 * t / (l1 + half * t))


def _urdf_file(vehicle: VehicleParams, body: BodyParams) -> Path:
    text = vehicle_urdf(vehicle, body)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"tractor_trailer_{digest}.urdf"
    if not path.exists():
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path


def _quat_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def _yaw_of(quat) -> float:
    x, y, z, w = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class SimWorld:
    """One PyBullet client holding the vehicle and the static world."""

    def __init__(self, vehicle: VehicleParams, world: World, physics: PhysicsConfig = PhysicsConfig(),
                 lidar: LidarConfig = LidarConfig(), body: BodyParams = BodyParams(), seed: int = 0,
                 gui: bool = False, movers: tuple = ()):
        self.vehicle, self.world, self.physics, self.body = vehicle, world, physics, body
        self.movers = tuple(movers)
        self.client = pb.connect(pb.GUI if gui else pb.DIRECT)
        self.rng = np.random.default_rng(seed)
        self.lidar = Lidar(lidar, seed=seed + 1)
        self._physics_steps = 0
        self._build()
        self._imu_bias = np.concatenate([self.rng.normal(0, physics.imu_accel_bias, 3),
                                         self.rng.normal(0, physics.imu_gyro_bias, 3)])
        self._last_lin_vel = np.zeros(3)
        self._contact_active = False
        self.collision_events = 0
        self.command = (0.0, 0.0)
        self.braking = True

    @property
    def time(self) -> float:
        """Simulated time [s]: a whole number of physics steps (no accumulated rounding)."""
        return self._physics_steps * self.physics.physics_dt

    # -- construction -------------------------------------------------------------------
    def _build(self) -> None:
        c = self.client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setTimeStep(self.physics.physics_dt, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSolverIterations=50, physicsClientId=c)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.ground = pb.createMultiBody(0, plane, physicsClientId=c)
        pb.changeDynamics(self.ground, -1, lateralFriction=self.physics.friction, physicsClientId=c)
        self.static_ids: list[int] = []
        for obj in (*self.world.cylinders, *self.world.boxes):
            if isinstance(obj, Cylinder):
                shape = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=obj.radius, height=obj.height,
                                                physicsClientId=c)
                visual = pb.createVisualShape(pb.GEOM_CYLINDER, radius=obj.radius, length=obj.height,
                                              rgbaColor=(0.9, 0.6, 0.1, 1) if obj.kind == "obstacle" else
                                              (0.6, 0.6, 0.6, 1), physicsClientId=c)
                pos, yaw = (obj.x, obj.y, obj.height / 2.0), 0.0
            else:
                half = [s / 2.0 for s in obj.size]
                shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
                visual = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=(0.7, 0.7, 0.65, 1),
                                              physicsClientId=c)
                pos, yaw = (obj.x, obj.y, obj.size[2] / 2.0), obj.yaw
            self.static_ids.append(pb.createMultiBody(0, shape, visual, pos, _quat_yaw(yaw), physicsClientId=c))
        self.mover_ids: list[int] = []
        for m in self.movers:
            shape = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=m.radius, height=OBSTACLE_HEIGHT, physicsClientId=c)
            visual = pb.createVisualShape(pb.GEOM_CYLINDER, radius=m.radius, length=OBSTACLE_HEIGHT,
                                          rgbaColor=(0.2, 0.5, 0.9, 1), physicsClientId=c)
            x, y = m.position(0.0)
            self.mover_ids.append(pb.createMultiBody(0, shape, visual, (x, y, OBSTACLE_HEIGHT / 2.0),
                                                     physicsClientId=c))
        for body in (self.ground, *self.static_ids, *self.mover_ids):   # Bullet's default group for static bodies varies
            pb.setCollisionFilterGroupMask(body, -1, WORLD_GROUP, 0xFFFF, physicsClientId=c)
        self.robot = pb.loadURDF(str(_urdf_file(self.vehicle, self.body)), [0, 0, self.vehicle.wheel_radius],
                                 flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        self.joints = {pb.getJointInfo(self.robot, j, physicsClientId=c)[1].decode(): j
                       for j in range(pb.getNumJoints(self.robot, physicsClientId=c))}
        self.links = {pb.getJointInfo(self.robot, j, physicsClientId=c)[12].decode(): j
                      for j in range(pb.getNumJoints(self.robot, physicsClientId=c))}
        for link in [-1, *self.links.values()]:
            pb.setCollisionFilterGroupMask(self.robot, link, VEHICLE_GROUP, 0xFFFF, physicsClientId=c)
        wheels = [n for n in self.joints if n.endswith("_wheel_joint")]
        for name in wheels:
            link = self.joints[name]
            pb.changeDynamics(self.robot, link, lateralFriction=self.physics.friction, rollingFriction=0.0,
                              spinningFriction=0.0, physicsClientId=c)
        for name in self.joints:   # free every joint motor; the PID below drives the active ones
            pb.setJointMotorControl2(self.robot, self.joints[name], pb.VELOCITY_CONTROL, force=0.0,
                                     physicsClientId=c)
        self._base_inertial = np.array(pb.getDynamicsInfo(self.robot, -1, physicsClientId=c)[3])

    # -- state ----------------------------------------------------------------------------
    def reset(self, state: np.ndarray) -> None:
        """Place the vehicle at planner state ``(x, y, yaw, hitch)`` (trailer axle midpoint), at rest,
        and let it settle on its wheels for 0.3 s with the brakes on."""
        self.reset_pose(state)
        self.command = (0.0, 0.0)
        self.braking = True
        for _ in range(int(round(0.3 / self.physics.physics_dt))):
            self._apply_motors()
            pb.stepSimulation(physicsClientId=self.client)
        self._last_lin_vel = np.zeros(3)

    def reset_pose(self, state: np.ndarray) -> None:
        """Teleport the vehicle to planner state ``(x, y, yaw, hitch_1, ..., hitch_N)`` without stepping
        physics."""
        v = self.vehicle
        state = [float(s) for s in state[:v.state_size]]
        sx, sy, yaw1 = v.axle_poses(state)[0]          # the tractor's rear axle
        s1 = np.array([sx, sy, v.wheel_radius + 0.01])
        rot = np.array(pb.getMatrixFromQuaternion(_quat_yaw(yaw1))).reshape(3, 3)
        com = s1 + rot @ self._base_inertial
        pb.resetBasePositionAndOrientation(self.robot, com.tolist(), _quat_yaw(yaw1), physicsClientId=self.client)
        pb.resetBaseVelocity(self.robot, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        hitches = dict(zip(v.hitch_joints, state[3:]))
        for name, j in self.joints.items():
            pb.resetJointState(self.robot, j, hitches.get(name, 0.0), 0.0, physicsClientId=self.client)

    def _link_frame(self, link: str) -> tuple[np.ndarray, tuple]:
        s = pb.getLinkState(self.robot, self.links[link], computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(s[4]), s[5]

    def tractor_pose(self) -> tuple[np.ndarray, float]:
        """Rear-axle midpoint (x, y, z) and tractor yaw."""
        com, quat = pb.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        rot = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        return np.array(com) - rot @ self._base_inertial, _yaw_of(quat)

    def trailer_pose(self) -> tuple[np.ndarray, tuple]:
        """The last trailer's axle midpoint (x, y, z at wheel-centre height) and its quaternion."""
        kingpin, quat = self._link_frame(self.vehicle.trailer_links[-1])
        rot = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        return kingpin + rot @ np.array([-self.vehicle.trailers[-1].length, 0.0, 0.0]), quat

    def hitch_angle(self) -> float:
        """The first trailer's hitch angle [rad]."""
        return pb.getJointState(self.robot, self.joints["hitch_joint"], physicsClientId=self.client)[0]

    def hitch_angles(self) -> list[float]:
        """Every hitch angle [rad], front to back."""
        return [s[0] for s in pb.getJointStates(self.robot, [self.joints[n] for n in self.vehicle.hitch_joints],
                                                physicsClientId=self.client)]

    def state(self) -> np.ndarray:
        """Planner state ``(x, y, yaw, hitch_1, ..., hitch_N)`` of the simulated vehicle (ground truth)."""
        pos, quat = self.trailer_pose()
        return np.array([pos[0], pos[1], _yaw_of(quat), *self.hitch_angles()])

    def joint_states(self) -> tuple[list[str], list[float], list[float]]:
        names = sorted(n for n in self.joints if not n.endswith(("imu_joint", "velodyne_joint")))
        states = pb.getJointStates(self.robot, [self.joints[n] for n in names], physicsClientId=self.client)
        return names, [s[0] for s in states], [s[1] for s in states]

    def rear_wheel_speeds(self) -> tuple[float, float]:
        """Ground speed of the left and right rear wheel from their spin [m/s] (slip included)."""
        states = pb.getJointStates(self.robot, [self.joints["rear_left_wheel_joint"], self.joints["rear_right_wheel_joint"]],
                                   physicsClientId=self.client)
        return states[0][1] * self.vehicle.wheel_radius, states[1][1] * self.vehicle.wheel_radius

    def lidar_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, quat = self._link_frame("velodyne")
        return pos, np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)

    # -- actuation ------------------------------------------------------------------------
    def set_command(self, speed: float, steer: float, brake: bool = False) -> None:
        self.command = (float(speed), float(steer))
        self.braking = bool(brake)

    def _apply_motors(self) -> None:
        c, p, v = self.client, self.physics, self.vehicle
        speed, steer = self.command
        left, right = ackermann_angles(steer, v)
        for name, angle in (("front_left_steer_joint", left), ("front_right_steer_joint", right)):
            pb.setJointMotorControl2(self.robot, self.joints[name], pb.POSITION_CONTROL, targetPosition=angle,
                                     positionGain=p.steer_position_gain, velocityGain=p.steer_velocity_gain,
                                     force=p.steer_max_force, physicsClientId=c)
        curvature = math.tan(steer) / v.tractor_wheelbase
        half = v.track_width / 2.0
        if self.braking:
            targets, torque = (0.0, 0.0), p.brake_torque
        else:
            targets = (speed * (1.0 - curvature * half) / v.wheel_radius,
                       speed * (1.0 + curvature * half) / v.wheel_radius)
            torque = p.wheel_max_torque
        for name, omega in zip(("rear_left_wheel_joint", "rear_right_wheel_joint"), targets):
            pb.setJointMotorControl2(self.robot, self.joints[name], pb.VELOCITY_CONTROL, targetVelocity=omega,
                                     velocityGain=p.wheel_velocity_gain, force=torque, physicsClientId=c)
        brake_free = p.brake_torque if self.braking else 0.0   # passive wheels are braked only when stopping
        for name in ("front_left_wheel_joint", "front_right_wheel_joint", "trailer_left_wheel_joint",
                     "trailer_right_wheel_joint"):
            pb.setJointMotorControl2(self.robot, self.joints[name], pb.VELOCITY_CONTROL, targetVelocity=0.0,
                                     force=brake_free, physicsClientId=c)

    def step(self, duration: float) -> int:
        """Advance by a whole number of physics steps covering ``duration`` [s]; returns the count."""
        n = max(1, int(round(duration / self.physics.physics_dt)))
        for _ in range(n):
            self._apply_motors()
            pb.stepSimulation(physicsClientId=self.client)
            self._physics_steps += 1
            self._place_movers()
            self._update_contacts()
        return n

    def _place_movers(self) -> None:
        """Put every moving obstacle where its script says at the current time."""
        for body, (x, y, _) in zip(self.mover_ids, circles_at(self.movers, self.time)):
            pb.resetBasePositionAndOrientation(body, (float(x), float(y), OBSTACLE_HEIGHT / 2.0), (0, 0, 0, 1),
                                               physicsClientId=self.client)

    def mover_circles(self) -> np.ndarray:
        """True centres and radii (K, 3) of the moving obstacles now."""
        return circles_at(self.movers, self.time)

    def world_now(self) -> World:
        """The static world with the moving obstacles where they are now (what the lidar sees)."""
        return self.world.with_obstacles(self.mover_circles()) if self.movers else self.world

    def _update_contacts(self) -> None:
        touching = any(c[2] != self.ground for c in pb.getContactPoints(bodyA=self.robot, physicsClientId=self.client)
                       if c[2] != self.robot)
        if touching and not self._contact_active:
            self.collision_events += 1
        self._contact_active = touching

    # -- sensors --------------------------------------------------------------------------
    def scan(self, backend: str = "analytic") -> np.ndarray:
        """One lidar revolution in the ``velodyne`` frame (structured points)."""
        origin, rot = self.lidar_pose()
        dirs = self.lidar.directions(rot)
        if backend == "analytic":
            dist, kind = cast_rays(self.world_now(), origin, dirs, self.lidar.config.max_range)
        elif backend == "pybullet":
            dist, kind = self.raycast(origin, dirs)
        else:
            raise ValueError(f"lidar backend: must be analytic or pybullet, got {backend!r}")
        return self.lidar.points(dist, kind)

    def raycast(self, origin: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """PyBullet ``rayTestBatch`` against everything but the vehicle (mask skips its group)."""
        max_range = self.lidar.config.max_range
        starts = np.broadcast_to(origin, dirs.shape)
        ends = origin + dirs * max_range
        dist = np.full(len(dirs), np.inf)
        kind = np.zeros(len(dirs), dtype=np.uint8)
        obstacle_ids = {sid for sid, obj in zip(self.static_ids, (*self.world.cylinders, *self.world.boxes))
                        if obj.kind == "obstacle"} | set(self.mover_ids)
        batch = pb.MAX_RAY_INTERSECTION_BATCH_SIZE - 1
        for lo in range(0, len(dirs), batch):
            hits = pb.rayTestBatch(starts[lo:lo + batch].tolist(), ends[lo:lo + batch].tolist(), numThreads=0,
                                   collisionFilterMask=WORLD_GROUP, physicsClientId=self.client)
            for i, h in enumerate(hits):
                if h[0] < 0 or h[0] == self.robot:
                    continue
                dist[lo + i] = h[2] * max_range
                kind[lo + i] = 1 if h[0] == self.ground else (3 if h[0] in obstacle_ids else 2)
        return dist, kind

    def imu(self, dt: float) -> tuple[np.ndarray, np.ndarray, tuple]:
        """(linear acceleration, angular velocity) in the IMU frame, and its orientation quaternion.

        Acceleration is the finite difference of the link velocity over ``dt`` plus gravity
        (what an accelerometer measures), with seeded white noise and a constant bias.
        """
        s = pb.getLinkState(self.robot, self.links["imu_link"], computeLinkVelocity=1,
                            computeForwardKinematics=True, physicsClientId=self.client)
        quat = s[5]
        rot = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        lin, ang = np.array(s[6]), np.array(s[7])
        acc_world = (lin - self._last_lin_vel) / dt + np.array([0.0, 0.0, 9.81])
        self._last_lin_vel = lin
        p = self.physics
        acc = rot.T @ acc_world + self._imu_bias[:3] + self.rng.normal(0, p.imu_accel_noise, 3)
        gyro = rot.T @ ang + self._imu_bias[3:] + self.rng.normal(0, p.imu_gyro_noise, 3)
        return acc, gyro, quat

    def close(self) -> None:
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None
