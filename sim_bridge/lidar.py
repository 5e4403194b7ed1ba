"""A Velodyne VLP-16 model: ray pattern, noise, dropout and the point layout of its driver.

Pure NumPy. The ray casting itself is done either analytically against the world's
primitives (:func:`sim_bridge.geometry.cast_rays`, the default, a few ms per scan) or by
PyBullet's ``rayTestBatch`` (:meth:`sim_bridge.world.SimWorld.raycast`); both take the
unit directions of :meth:`Lidar.directions`.

Points are returned in the sensor frame (``velodyne``: x forward, y left, z up) with the
fields of the ROS velodyne driver: x, y, z, intensity (float32) and ring (uint16, 0 is
the lowest beam).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from tt_common.points import POINT_DTYPE


INTENSITY = {1: 10.0, 2: 60.0, 3: 100.0}
"""Return intensity per hit kind (ground, structure, obstacle): a crude reflectivity."""


@dataclasses.dataclass(frozen=True)
class LidarConfig:
    channels: int = 16
    min_elevation_deg: float = -15.0
    max_elevation_deg: float = 15.0
    resolution_deg: float = 0.2
    """Azimuth step [deg]; 0.2 deg is a VLP-16 at 10 Hz (1800 columns)."""
    max_range: float = 100.0
    min_range: float = 0.4
    rate_hz: float = 10.0
    range_noise: float = 0.01
    """Std of the range noise [m] (a VLP-16 is specified at +-3 cm)."""
    dropout: float = 0.0
    """Probability that a return is lost."""

    def __post_init__(self) -> None:
        if self.channels < 1:
            raise ValueError(f"lidar.channels: must be >= 1, got {self.channels}")
        if not 0.01 <= self.resolution_deg <= 10.0:
            raise ValueError(f"lidar.resolution_deg: must be within [0.01, 10], got {self.resolution_deg}")
        if self.max_range <= self.min_range:
            raise ValueError(f"lidar.max_range: must exceed min_range {self.min_range}, got {self.max_range}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"lidar.dropout: must be within [0, 1), got {self.dropout}")
        if self.range_noise < 0.0:
            raise ValueError(f"lidar.range_noise: must be >= 0, got {self.range_noise}")
        if self.rate_hz <= 0.0:
            raise ValueError(f"lidar.rate_hz: must be > 0, got {self.rate_hz}")


class Lidar:
    """Ray pattern plus the noise model; :meth:`points` turns ranges into a driver-like cloud."""

    def __init__(self, config: LidarConfig = LidarConfig(), seed: int = 0):
        self.config = config
        c = config
        if c.channels == 1:
            elev = np.array([math.radians(c.min_elevation_deg)])
        else:
            elev = np.radians(np.linspace(c.min_elevation_deg, c.max_elevation_deg, c.channels))
        columns = int(round(360.0 / c.resolution_deg))
        az = np.radians(np.arange(columns) * 360.0 / columns)
        el_grid, az_grid = np.meshgrid(elev, az, indexing="ij")      # (channels, columns)
        self.ring = np.repeat(np.arange(c.channels, dtype=np.uint16), columns)
        ce = np.cos(el_grid).ravel()
        self._dirs = np.stack([ce * np.cos(az_grid).ravel(), ce * np.sin(az_grid).ravel(),
                               np.sin(el_grid).ravel()], axis=1)
        self._rng = np.random.default_rng(seed)

    @property
    def n_rays(self) -> int:
        return len(self._dirs)

    def directions(self, rotation: np.ndarray | None = None) -> np.ndarray:
        """Unit ray directions, in the sensor frame or rotated by ``rotation`` (3x3, sensor->map)."""
        if rotation is None:
            return self._dirs
        return self._dirs @ np.asarray(rotation).T

    def points(self, distance: np.ndarray, kind: np.ndarray) -> np.ndarray:
        """Noisy sensor-frame points (structured :data:`POINT_DTYPE`) from per-ray hit distances."""
        c = self.config
        keep = np.isfinite(distance) & (distance >= c.min_range)
        if c.dropout > 0.0:
            keep &= self._rng.random(len(distance)) >= c.dropout
        d = distance[keep]
        if c.range_noise > 0.0:
            d = d + self._rng.normal(0.0, c.range_noise, d.shape)
        xyz = self._dirs[keep] * d[:, None]
        out = np.zeros(len(d), dtype=POINT_DTYPE)
        out["x"], out["y"], out["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
        k = kind[keep]
        out["intensity"] = np.select([k == 1, k == 2, k == 3], [INTENSITY[1], INTENSITY[2], INTENSITY[3]], 0.0)
        out["ring"] = self.ring[keep]
        return out


def xyz(points: np.ndarray) -> np.ndarray:
    """(n, 3) float64 coordinates of a structured cloud."""
    return np.stack([points["x"], points["y"], points["z"]], axis=1).astype(float)
