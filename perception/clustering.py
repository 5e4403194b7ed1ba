"""Euclidean clustering of the non-ground points into circular obstacles, with stable track ids.

Pure NumPy + open3d (its DBSCAN with ``min_points = 1`` is exactly Euclidean clustering:
single linkage at the distance tolerance). No rclpy.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import open3d as o3d


@dataclasses.dataclass(frozen=True)
class ClusterConfig:
    tolerance: float = 0.6
    """Two points closer than this belong to one cluster [m]."""
    min_points: int = 8
    max_points: int = 20000
    max_diameter: float = 8.0
    """Bigger clusters are structures (walls, buildings), not reported as circular obstacles [m]."""

    def __post_init__(self) -> None:
        if self.tolerance <= 0:
            raise ValueError(f"cluster.tolerance: must be > 0, got {self.tolerance}")
        if not 1 <= self.min_points <= self.max_points:
            raise ValueError(f"cluster.min_points: must be within [1, max_points], got {self.min_points}")
        if self.max_diameter <= 0:
            raise ValueError(f"cluster.max_diameter: must be > 0, got {self.max_diameter}")


def euclidean_clusters(points: np.ndarray, config: ClusterConfig = ClusterConfig()) -> list[np.ndarray]:
    """Index arrays of the clusters with ``min_points <= size <= max_points``."""
    if len(points) == 0:
        return []
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=float)))
    labels = np.asarray(cloud.cluster_dbscan(eps=config.tolerance, min_points=1, print_progress=False))
    if labels.size == 0 or labels.max() < 0:
        return []
    order = np.argsort(labels, kind="stable")
    counts = np.bincount(labels[labels >= 0])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    out = []
    for start, count in zip(starts, counts):
        if config.min_points <= count <= config.max_points:
            out.append(order[start:start + count])
    return out


def fit_circle(xy: np.ndarray, viewpoint: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Centre and radius of a circle through 2D points (Kasa's algebraic fit).

    A lidar sees only the near side of a cylinder: the least-squares circle through that arc
    recovers the true centre where a centroid would be biased toward the sensor. For arcs
    too flat or too few points to fit, the centroid pushed back from ``viewpoint`` by the
    half-extent is returned.
    """
    centroid = xy.mean(axis=0)
    extent = float(np.max(np.linalg.norm(xy - centroid, axis=1))) if len(xy) else 0.0
    if len(xy) >= 6 and extent > 0.05:
        a = np.column_stack([xy, np.ones(len(xy))])
        b = -(xy ** 2).sum(axis=1)
        sol, *_ = np.linalg.lstsq(a, b, rcond=None)
        centre = -sol[:2] / 2.0
        r2 = float(centre @ centre - sol[2])
        if r2 > 0:
            centre, radius = _geometric_refine(xy, centre, math.sqrt(r2))
            if 0.5 * extent <= radius <= 3.0 * extent + 0.1:
                return centre, radius
    if viewpoint is not None:
        away = centroid - viewpoint
        norm = np.linalg.norm(away)
        if norm > 1e-9:
            return centroid + away / norm * extent * 0.5, max(extent, 0.05)
    return centroid, max(extent, 0.05)


def _geometric_refine(xy: np.ndarray, centre: np.ndarray, radius: float, iterations: int = 10
                      ) -> tuple[np.ndarray, float]:
    """Gauss-Newton on the geometric distances |p - c| - r: removes Kasa's short-arc bias.

    The 3x3 normal equations are summed with dot products and solved by Cramer's rule in
    plain floats: a cluster has tens of points, so NumPy's per-call overhead is the cost."""
    x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    n = float(len(x))
    cx, cy, r = float(centre[0]), float(centre[1]), float(radius)
    for _ in range(iterations):
        dx, dy = x - cx, y - cy
        dist = np.sqrt(dx * dx + dy * dy)
        if dist.min() < 1e-9:
            break
        ux, uy = dx / dist, dy / dist
        res = dist - r
        # J = [-ux, -uy, -1]: J^T J and -J^T res
        a11, a12, a13 = float(ux @ ux), float(ux @ uy), float(ux.sum())
        a22, a23, a33 = float(uy @ uy), float(uy.sum()), n
        b1, b2, b3 = float(ux @ res), float(uy @ res), float(res.sum())
        m11, m12, m13 = a22 * a33 - a23 * a23, a13 * a23 - a12 * a33, a12 * a23 - a13 * a22
        det = a11 * m11 + a12 * m12 + a13 * m13
        if abs(det) < 1e-12:
            break
        m22, m23, m33 = a11 * a33 - a13 * a13, a12 * a13 - a11 * a23, a11 * a22 - a12 * a12
        step = ((m11 * b1 + m12 * b2 + m13 * b3) / det, (m12 * b1 + m22 * b2 + m23 * b3) / det,
                (m13 * b1 + m23 * b2 + m33 * b3) / det)
        cx, cy, r = cx + step[0], cy + step[1], r + step[2]
        if math.sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2) < 1e-6:
            break
    if not (math.isfinite(cx) and math.isfinite(cy) and math.isfinite(r) and r > 0):
        return centre, radius
    return np.array([cx, cy]), r


def is_straight(xy: np.ndarray, tolerance: float = 0.05, min_length: float = 1.0) -> bool:
    """True for a cluster lying on a line (a wall seen edge-on or cut by the range crop)."""
    if len(xy) < 3:
        return False
    centred = xy - xy.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    along = centred @ vt[0]
    across = centred @ vt[1]
    return float(np.ptp(along)) >= min_length and float(np.sqrt(np.mean(across ** 2))) < tolerance


@dataclasses.dataclass
class Detection:
    x: float
    y: float
    radius: float
    points: int
    height: float = 0.0
    """Highest point of the cluster above the map's z = 0 [m]."""
    xy: np.ndarray | None = dataclasses.field(default=None, repr=False, compare=False)
    """The cluster's points (K, 2) in the map frame (at most 200, evenly subsampled)."""


def detect_obstacles(points_map: np.ndarray, viewpoint: np.ndarray,
                     config: ClusterConfig = ClusterConfig()) -> tuple[list[Detection], int]:
    """Circular obstacles in the map frame from non-ground points in the map frame.

    Returns the detections and the number of clusters rejected as too large (structures).
    """
    return classify_clusters(points_map, euclidean_clusters(points_map, config), viewpoint, config)


def classify_clusters(points_map: np.ndarray, clusters: list[np.ndarray], viewpoint: np.ndarray,
                      config: ClusterConfig = ClusterConfig()) -> tuple[list[Detection], int]:
    """Circles fitted to the ``clusters`` (index arrays into ``points_map``) that are not structures.

    Euclidean clusters do not change under a rigid motion, so they can be found in the sensor
    frame before the scan's pose is known; only this step needs the map frame.
    """
    detections, structures = [], 0
    for idx in clusters:
        xy = points_map[idx, :2]
        span = np.ptp(xy, axis=0)
        if float(np.hypot(*span)) > config.max_diameter or is_straight(xy):
            structures += 1
            continue
        centre, radius = fit_circle(xy, viewpoint[:2])
        if 2.0 * radius > config.max_diameter:
            structures += 1
            continue
        step = max(1, len(xy) // 200)
        detections.append(Detection(float(centre[0]), float(centre[1]), float(radius), len(idx),
                                    float(points_map[idx, 2].max()), np.array(xy[::step], dtype=float)))
    return detections, structures


@dataclasses.dataclass
class Track:
    id: int
    x: float
    y: float
    radius: float
    hits: int = 1
    misses: int = 0
    vx: float = 0.0
    """Velocity estimate [m/s] (zero until the track is :attr:`moving`)."""
    vy: float = 0.0
    moving: bool = False
    """Seen to move (see :class:`ObstacleTracker`); stays so for the track's life."""
    kf: "VelocityFilter | None" = None
    history: list = dataclasses.field(default_factory=list)
    """``(time, x, y, points)`` of the detections of the last :attr:`ObstacleTracker.window` seconds."""


class VelocityFilter:
    """Constant-velocity Kalman filter on a cluster centre: state ``(x, y, vx, vy)``, measured ``(x, y)``.

    ``accel`` is the std of the unmodelled acceleration [m/s^2] (white-noise acceleration model),
    ``noise`` the std of a measured centre [m]."""

    def __init__(self, x: float, y: float, accel: float = 1.0, noise: float = 0.15, speed0: float = 2.0):
        self.s = np.array([x, y, 0.0, 0.0])
        self.P = np.diag([noise ** 2, noise ** 2, speed0 ** 2, speed0 ** 2])
        self.q, self.r = accel ** 2, noise ** 2

    def predict(self, dt: float) -> None:
        if dt <= 0.0:
            return
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        g = np.array([0.5 * dt * dt, dt])
        block = self.q * np.outer(g, g)
        Q = np.zeros((4, 4))
        Q[np.ix_([0, 2], [0, 2])] = block
        Q[np.ix_([1, 3], [1, 3])] = block
        self.s = F @ self.s
        self.P = F @ self.P @ F.T + Q

    def correct(self, x: float, y: float) -> None:
        H = np.zeros((2, 4))
        H[0, 0] = H[1, 1] = 1.0
        S = H @ self.P @ H.T + self.r * np.eye(2)
        K = self.P @ H.T @ np.linalg.inv(S)
        self.s = self.s + K @ (np.array([x, y]) - H @ self.s)
        self.P = (np.eye(4) - K @ H) @ self.P

    @property
    def speed(self) -> float:
        return float(math.hypot(self.s[2], self.s[3]))


class ObstacleTracker:
    """Nearest-neighbour association keeping an obstacle's id stable from scan to scan, with a
    velocity estimate per track.

    A track is confirmed after ``confirm`` hits. Every track runs a constant-velocity Kalman
    filter (:class:`VelocityFilter`) on its cluster centre, and keeps its detections of the last
    ``window`` seconds. A track is :attr:`Track.moving` from the first scan where those detections,
    spanning at least 0.75 ``window``, lie on a straight line at constant speed (least squares:
    residual RMS below ``0.1 m + 0.1 radius``) faster than ``moving_speed``, over a distance of more
    than ``moving_distance`` + its radius, and where the cluster's points themselves moved (their
    median distance from the oldest detection's points is over half that distance); it stays
    moving for its life: its position and velocity are the filter's, and it is associated at its
    predicted position. Other tracks are static: position and radius are smoothed (``smoothing``)
    and their velocity is zero. The centre of a circle fitted to a building corner or a wall's end
    jumps and slides as the viewpoint changes, by up to about its radius, while its points stay on
    the same walls; a cart's points walk with it.

    A static track is dropped after ``max_misses`` scans without a detection within ``gate`` of it
    while it lies within the sensing range: an obstacle the vehicle has driven away from stays on
    the map. A moving track is dropped after ``max_misses`` scans without one, wherever it is.
    """

    def __init__(self, gate: float = 1.5, confirm: int = 2, max_misses: int = 5, smoothing: float = 0.3,
                 moving_speed: float = 0.3, moving_distance: float = 1.0, accel: float = 1.0, window: float = 2.0):
        self.gate, self.confirm, self.max_misses, self.alpha = gate, confirm, max_misses, smoothing
        self.moving_speed, self.moving_distance, self.accel = moving_speed, moving_distance, accel
        self.window = window
        self.tracks: list[Track] = []
        self._next_id = 0
        self._last_time: float | None = None

    def update(self, detections: list[Detection], viewpoint: np.ndarray | None = None,
               sensing_range: float = math.inf, time: float | None = None) -> list[Track]:
        """Associate one scan's ``detections``; ``time`` [s] is the scan's stamp (the filters' step;
        without it scans are taken 0.1 s apart)."""
        dt = 0.1 if time is None or self._last_time is None else max(0.0, time - self._last_time)
        if time is not None:
            self._last_time = time
        for t in self.tracks:
            t.kf.predict(dt)
            if t.moving:
                t.x, t.y = float(t.kf.s[0]), float(t.kf.s[1])
        unmatched = list(range(len(detections)))
        pairs = []
        for ti, t in enumerate(self.tracks):
            for di in unmatched:
                d = detections[di]
                dist = math.hypot(d.x - t.x, d.y - t.y)
                if dist < self.gate + 0.5 * max(t.radius, d.radius):
                    pairs.append((dist, ti, di))
        pairs.sort()
        used_t, used_d = set(), set()
        for _, ti, di in pairs:
            if ti in used_t or di in used_d:
                continue
            used_t.add(ti)
            used_d.add(di)
            t, d = self.tracks[ti], detections[di]
            a = self.alpha
            t.kf.correct(d.x, d.y)
            t.radius = (1 - a) * t.radius + a * d.radius
            now = time if time is not None else (t.history[-1][0] + 0.1 if t.history else 0.0)
            t.history = [h for h in t.history if h[0] > now - self.window] + [(now, d.x, d.y, d.xy)]
            if not t.moving and self._walks(t):
                t.moving = True
            if t.moving:
                t.x, t.y = float(t.kf.s[0]), float(t.kf.s[1])
                t.vx, t.vy = float(t.kf.s[2]), float(t.kf.s[3])
            else:
                t.x, t.y = (1 - a) * t.x + a * d.x, (1 - a) * t.y + a * d.y
            t.hits += 1
            t.misses = 0
        for ti, t in enumerate(self.tracks):
            if ti in used_t:
                continue
            if t.moving or viewpoint is None or \
                    math.hypot(t.x - viewpoint[0], t.y - viewpoint[1]) < sensing_range - t.radius:
                t.misses += 1
        self.tracks = [t for t in self.tracks if t.misses <= self.max_misses]
        for di, d in enumerate(detections):
            if di not in used_d and not any(math.hypot(d.x - t.x, d.y - t.y) < max(t.radius, d.radius)
                                            for t in self.tracks):
                # a fragment of an obstacle already tracked (split by occlusion) starts no new track
                now = time if time is not None else 0.0
                self.tracks.append(Track(self._next_id, d.x, d.y, d.radius, kf=VelocityFilter(d.x, d.y, self.accel),
                                         history=[(now, d.x, d.y, d.xy)]))
                self._next_id += 1
        self._merge()
        return self.confirmed()

    def _walks(self, t: Track) -> bool:
        """Whether the track's recent detections show steady motion (see the class docstring)."""
        h = np.array([e[:3] for e in t.history], float)
        if len(h) < 5 or h[-1, 0] - h[0, 0] < 0.75 * self.window:
            return False
        tc = h[:, 0] - h[:, 0].mean()
        A = np.column_stack([np.ones(len(h)), tc])
        coef, *_ = np.linalg.lstsq(A, h[:, 1:], rcond=None)      # (2, 2): offsets, velocities
        residual = h[:, 1:] - A @ coef
        rms = float(np.sqrt(np.mean(np.sum(residual ** 2, axis=1))))
        speed = float(np.hypot(*coef[1]))
        span = speed * (h[-1, 0] - h[0, 0])
        if not (speed > self.moving_speed and rms < 0.1 + 0.1 * t.radius and span > self.moving_distance + t.radius):
            return False
        # the points themselves moved (not only the fitted centre, which slides along a building's
        # corner as the viewpoint changes): the newest cluster's points lie, at the median, farther than
        # half the distance travelled from the oldest one's
        old, new = t.history[0][3], t.history[-1][3]
        if old is None or new is None or not len(old) or not len(new):
            return True
        gap = np.sqrt(((new[:, None, :] - old[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
        return float(np.median(gap)) > 0.5 * span

    def _merge(self) -> None:
        """Tracks whose circles overlap by more than half the smaller radius are one obstacle: keep the oldest."""
        self.tracks.sort(key=lambda t: t.id)
        kept: list[Track] = []
        for t in self.tracks:
            twin = next((k for k in kept if math.hypot(k.x - t.x, k.y - t.y) < max(k.radius, t.radius)), None)
            if twin is None:
                kept.append(t)
            else:
                twin.hits = max(twin.hits, t.hits)
        self.tracks = kept

    def confirmed(self) -> list[Track]:
        return [t for t in self.tracks if t.hits >= self.confirm]
