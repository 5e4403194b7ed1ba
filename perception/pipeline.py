"""The lidar obstacle pipeline as one pure function, shared by the perception node and the benchmarks."""

from __future__ import annotations

import dataclasses

import numpy as np

from perception.clustering import ClusterConfig, Detection, classify_clusters, euclidean_clusters
from perception.filters import crop_range, ground_by_height, ground_by_plane, remove_box, voxel_downsample


@dataclasses.dataclass(frozen=True)
class PerceptionConfig:
    voxel: float = 0.15
    """Voxel filter [m] (``/filtered_points``)."""
    min_range: float = 1.0
    max_range: float = 25.0
    """Obstacles are clustered within this range of the lidar [m]."""
    z_max: float = 1.0
    """Points higher than this above the lidar are ignored [m]."""
    ground_method: str = "plane"
    """``plane`` (RANSAC fit) or ``height`` (flat ground at the lidar height)."""
    ground_threshold: float = 0.25
    """Points within this height of the ground are ground [m]."""
    sensor_height: float = 1.8
    self_box_lo: tuple[float, float, float] = (-5.0, -0.8, -2.5)
    self_box_hi: tuple[float, float, float] = (3.0, 0.8, 0.5)
    """Box around the own vehicle in the lidar frame, removed before clustering [m]."""
    cluster: ClusterConfig = ClusterConfig()

    def __post_init__(self) -> None:
        if self.ground_method not in ("plane", "height"):
            raise ValueError(f"ground.method: must be plane or height, got {self.ground_method!r}")
        if not 0 <= self.min_range < self.max_range:
            raise ValueError(f"max_range: must exceed min_range {self.min_range}, got {self.max_range}")
        if self.voxel < 0 or self.ground_threshold <= 0:
            raise ValueError("voxel must be >= 0 and ground_threshold > 0")


@dataclasses.dataclass
class PerceptionOutput:
    filtered: np.ndarray
    no_ground: np.ndarray
    detections: list[Detection]
    structures: int


@dataclasses.dataclass
class PreparedScan:
    """The part of the pipeline that needs no pose, in the sensor frame."""
    filtered: np.ndarray
    no_ground: np.ndarray
    clusters: list[np.ndarray]
    """Index arrays into ``no_ground``."""


def prepare_scan(scan: np.ndarray, config: PerceptionConfig = PerceptionConfig()) -> PreparedScan:
    """Crop, self-filter, voxel filter, ground removal and Euclidean clustering of a sensor-frame scan.

    Needs no pose, so a node runs it while the scan is still being localized."""
    c = config
    pts = crop_range(scan, c.min_range, c.max_range, z_max=c.z_max)
    pts = remove_box(pts, np.array(c.self_box_lo), np.array(c.self_box_hi))
    filtered = voxel_downsample(pts, c.voxel)
    if c.ground_method == "height":
        ground = ground_by_height(filtered, c.sensor_height, c.ground_threshold)
    else:
        ground = ground_by_plane(filtered, c.ground_threshold, candidate_height=0.5, sensor_height=c.sensor_height)
    no_ground = filtered[~ground]
    return PreparedScan(filtered, no_ground, euclidean_clusters(no_ground, c.cluster))


def locate_obstacles(prepared: PreparedScan, lidar_pose: np.ndarray,
                     config: PerceptionConfig = PerceptionConfig()) -> tuple[list[Detection], int]:
    """Map-frame obstacles (and the count of structures) of a prepared scan, given its lidar pose in ``map``."""
    rot, origin = lidar_pose[:3, :3], lidar_pose[:3, 3]
    in_map = prepared.no_ground @ rot.T + origin
    return classify_clusters(in_map, prepared.clusters, origin, config.cluster)


def process_scan(scan: np.ndarray, lidar_pose: np.ndarray, config: PerceptionConfig = PerceptionConfig()
                 ) -> PerceptionOutput:
    """Sensor-frame scan + lidar pose in ``map`` -> filtered clouds (sensor frame) and map-frame obstacles."""
    prepared = prepare_scan(scan, config)
    detections, structures = locate_obstacles(prepared, lidar_pose, config)
    return PerceptionOutput(prepared.filtered, prepared.no_ground, detections, structures)
