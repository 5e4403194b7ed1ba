"""NDT scan matching and NDT mapping on open3d's ``registration_ndt``.

Pure (open3d + NumPy). Poses are 4x4 homogeneous transforms of the lidar (``velodyne``)
frame in ``map``. The lidar rides over the kingpin, so the matched pose is the hitch
point; :func:`trailer_axle_pose` turns it into the planner's state pose.

Matching runs coarse-to-fine (NDT cells of ``cells``, largest first): the coarse
cells give a wide basin of convergence, the fine ones the centimetres. After an
initialisation the first match can search the initial pose's neighbourhood
(:func:`search_starts`, a correlative search on a map occupancy grid), since NDT's basin
is about a metre and a few degrees wide.
"""

from __future__ import annotations

import dataclasses
import math
import time
import types
from pathlib import Path

import numpy as np
import open3d as o3d

from perception.filters import voxel_downsample

_REG = o3d.pipelines.registration


THREADS_DOC = ("open3d worker threads; 1 = bit-reproducible results (with more, its parallel sums vary in "
               "the last bits from run to run), 0 = all cores")


def set_threads(count: int) -> None:
    """open3d's worker threads in this process (registration and clustering). With more than one,
    its parallel sums add in a varying order, so the same scan matched twice differs in the last
    bits, and a lockstep run does not repeat; 1 makes every match bit-reproducible. 0 = all cores."""
    o3d.utility.set_max_threads(int(count) if count > 0 else 0)


MOTION_CORRECTION = 0.25
"""A match that moves its guess by more than this fraction of ``max_correction`` corrects the guess
rather than measuring motion: no velocity is taken from it (tracking corrections are centimetres)."""


SEARCH_CELL = 0.25
"""The search's occupancy grid cell and its x, y step [m]."""
SEARCH_YAW_STEP = 0.05
"""The search's yaw step [rad]."""
SEARCH_REFINED = 5
"""The search's best distinct starts that NDT refines; the fittest result wins."""
SEARCH_AMBIGUITY = 0.03
"""A search whose runner-up (a different pose) fits within this fitness of the best is refused as
ambiguous: a symmetric scene, or a search region holding two places that look alike."""
STRUCTURE_HEIGHT = (0.3, 8.0)
"""Only scan points between these heights above the ground (at the guess's height) score a search
start: flat ground matches everywhere; the top bounds the occupancy grid's layers [m]."""
SEARCH_RANGE = 30.0
"""... and only those within this range of the lidar: the grid's extent (and memory) stays that of a
30 m scan whatever ``max_range`` is [m]."""


@dataclasses.dataclass(frozen=True)
class NdtConfig:
    scan_voxel: float = 0.4
    """Voxel filter of the scan before matching [m]."""
    cells: tuple[float, ...] = (2.0, 1.0)
    """NDT cell sizes of the coarse-to-fine passes [m]."""
    max_iterations: int = 30
    tracking_gap: float = 0.15
    """While each scan follows a matched one within this time, only the finest cell is used: the
    constant-velocity guess is then centimetres off. After a gap, a rejected match or a
    (re-)initialisation, all the passes run [s]; 0 = always all."""
    min_fitness: float = 0.6
    """Below this fraction of scan points with an NDT cell, the match is rejected."""
    max_correction: float = 1.0
    """A match moving the prediction by more than this is rejected [m]."""
    max_range: float = 30.0
    """Scan points beyond this are ignored [m]."""
    map_voxel: float = 0.35
    """For matching, the map is thinned to one point per voxel of this size [m]: the NDT grid is
    built from every target point on each call, and a 1 m cell needs only a handful (open3d
    drops cells under 6; flat ground keeps about 8 at 0.35 m). 0 = the map as loaded."""
    target_margin: float = 1.0
    """The NDT target is the map near the scan: the map points within ``2 x cell + target_margin``
    (the coarsest cell of the passes run) of some scan point placed at the guess. open3d rebuilds
    its NDT grid from the whole target on every call, so the grid costs what the target holds;
    cells farther from every scan point than that are never looked up (the margin covers the
    guess's error) [m]."""
    min_points: int = 200
    search_xy: float = 2.0
    """The first match after an initialisation with ``search=True`` tries every position within
    +-``search_xy`` of the initial pose (x and y, on a grid of ``SEARCH_CELL``) [m]."""
    search_yaw: float = 0.35
    """... and every heading within +-``search_yaw`` of it (steps of ``SEARCH_YAW_STEP``) [rad]."""
    search_after: float = 1.0
    """When no match has been accepted for this long (scans rejected, or none came), the prediction is
    no longer to be trusted (a vehicle that stopped meanwhile is still predicted to move): the next
    match searches around it as after an initialisation [s]; 0 = never."""
    search_min_fitness: float = 0.8
    """A searched pose must fit at least this well (or ``min_fitness`` if higher): the search picks
    the best of many poses, and a wrong one that fits it best still fits worse than the right pose."""

    @property
    def searches(self) -> bool:
        """Whether a match may search at all (``search_xy`` or ``search_yaw`` above 0)."""
        return self.search_xy > 0 or self.search_yaw > 0

    def __post_init__(self) -> None:
        if not self.cells or any(c <= 0 for c in self.cells):
            raise ValueError(f"ndt.cells: expected positive cell sizes, got {self.cells}")
        for name in ("scan_voxel", "max_correction", "max_range"):
            if getattr(self, name) <= 0:
                raise ValueError(f"ndt.{name}: must be > 0, got {getattr(self, name)}")
        if self.map_voxel < 0:
            raise ValueError(f"ndt.map_voxel: must be >= 0, got {self.map_voxel}")
        if self.target_margin < 0:
            raise ValueError(f"ndt.target_margin: must be >= 0, got {self.target_margin}")
        if self.tracking_gap < 0:
            raise ValueError(f"ndt.tracking_gap: must be >= 0, got {self.tracking_gap}")
        if not 0.0 <= self.min_fitness <= 1.0:
            raise ValueError(f"ndt.min_fitness: must be within [0, 1], got {self.min_fitness}")
        if self.max_iterations < 1:
            raise ValueError(f"ndt.max_iterations: must be >= 1, got {self.max_iterations}")
        if not 0.0 <= self.search_xy <= 10.0:      # 10 m: 6,561 positions per heading, ~30 MB per array
            raise ValueError(f"ndt.search_xy: must be within [0, 10] m, got {self.search_xy}")
        if self.search_after < 0:
            raise ValueError(f"ndt.search_after: must be >= 0, got {self.search_after}")
        if not 0.0 <= self.search_min_fitness <= 1.0:
            raise ValueError(f"ndt.search_min_fitness: must be within [0, 1], got {self.search_min_fitness}")
        if not 0.0 <= self.search_yaw <= math.pi:
            raise ValueError(f"ndt.search_yaw: must be within [0, pi] rad, got {self.search_yaw}")


@dataclasses.dataclass
class MatchResult:
    transform: np.ndarray
    fitness: float
    rmse: float
    ok: bool
    reason: str
    seconds: float
    points: int
    passes: int = 0
    """NDT passes run (1 while tracking, ``len(cells)`` otherwise, 0 when there was too little to match)."""
    source: np.ndarray | None = None
    """The filtered scan points that were matched (sensor frame)."""
    searched: int = 0
    """Start poses the search scored (0: no search)."""
    guess: np.ndarray | None = None
    """The pose the match started from: the prediction, or the guess given."""


def to_cloud(points: np.ndarray) -> o3d.geometry.PointCloud:
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=float)))


MAP_COORDINATE_MAX = 1.0e5
"""Largest map coordinate [m] a map file may hold: the map frame's bound, as the planner's (a map
in UTM coordinates is shifted to a local origin first)."""


def load_map(path: str | Path) -> o3d.geometry.PointCloud:
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"map file {str(path)!r} does not exist")
    cloud = o3d.io.read_point_cloud(str(path))
    if len(cloud.points) == 0:
        raise ValueError(f"map file {str(path)!r} holds no points")
    xyz = np.asarray(cloud.points)
    bad = int(np.count_nonzero(~np.all(np.isfinite(xyz), axis=1) | np.any(np.abs(xyz) > MAP_COORDINATE_MAX, axis=1)))
    if bad:
        raise ValueError(f"map file {str(path)!r}: {bad} of its {len(xyz)} points are not finite or lie "
                         f"beyond +-{MAP_COORDINATE_MAX:g} m")
    return cloud


def save_map(cloud: o3d.geometry.PointCloud, path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.pcd")
    if not o3d.io.write_point_cloud(str(tmp), cloud, write_ascii=False, compressed=False):
        raise OSError(f"could not write {tmp}")
    tmp.replace(path)


def se2(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    t = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    t[:2, :2] = [[c, -s], [s, c]]
    t[:3, 3] = (x, y, z)
    return t


def yaw_of(transform: np.ndarray) -> float:
    return math.atan2(transform[1, 0], transform[0, 0])


def trailer_axle_pose(lidar: np.ndarray, trailer_length: float) -> tuple[float, float, float]:
    """(x, y, yaw) of the trailer axle midpoint from the lidar pose over the kingpin."""
    yaw = yaw_of(lidar)
    return (float(lidar[0, 3] - trailer_length * math.cos(yaw)), float(lidar[1, 3] - trailer_length * math.sin(yaw)),
            yaw)


class MapIndex:
    """The map's points bucketed by (x, y) cell: the points near a set of (x, y) positions come
    out in one gather, with no per-query search tree. Only occupied cells are stored (sorted cell
    keys), so a site map of any extent costs memory in its points, not in its area."""

    def __init__(self, xyz: np.ndarray, cell: float = 1.0):
        xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
        self.cell = cell
        self.lo = xyz[:, :2].min(axis=0) if len(xyz) else np.zeros(2)
        ij = np.floor((xyz[:, :2] - self.lo) / cell).astype(np.int64)
        self.shape = (ij.max(axis=0) + 1) if len(xyz) else np.ones(2, dtype=np.int64)
        key = ij[:, 0] * self.shape[1] + ij[:, 1]
        order = np.argsort(key, kind="stable")
        self.points = xyz[order]
        self.keys, first = np.unique(key[order], return_index=True)
        """The occupied cells' keys (row-major in :attr:`shape`), ascending; :attr:`first` and
        :attr:`count` give each one's points in :attr:`points`."""
        self.first = first
        self.count = np.diff(np.append(first, len(key)))

    def near(self, xy: np.ndarray, reach: float) -> np.ndarray:
        """Every map point within ``reach`` (per axis, so also in distance) of some row of ``xy``;
        none farther than ``reach + 2 cell`` per axis."""
        if len(xy) == 0 or len(self.points) == 0:
            return np.zeros((0, 3))
        r = int(math.ceil(reach / self.cell))
        ij = np.floor((np.asarray(xy, dtype=float) - self.lo) / self.cell).astype(np.int64)
        ij_lo = np.array([ij[:, 0].min(), ij[:, 1].min()])          # per column: axis-0 reductions are slow
        ij_hi = np.array([ij[:, 0].max(), ij[:, 1].max()])
        w0 = ij_lo - r                                               # the window around xy, in cells
        occupied = np.zeros(tuple(ij_hi + r + 1 - w0), dtype=bool)
        occupied[ij[:, 0] - w0[0], ij[:, 1] - w0[1]] = True
        # square dilation by r cells, separably, from cumulative counts
        for axis in (0, 1):
            n = occupied.shape[axis]
            c = np.cumsum(occupied, axis=axis, dtype=np.int32)
            c = np.concatenate([np.zeros_like(c.take([0], axis=axis)), c], axis=axis)
            occupied = c.take(np.minimum(np.arange(n) + r + 1, n), axis=axis) > c.take(
                np.maximum(np.arange(n) - r, 0), axis=axis)
        lo, hi = np.maximum(w0, 0), np.minimum(w0 + occupied.shape, self.shape)   # clipped to the map
        if np.any(hi <= lo):
            return np.zeros((0, 3))
        window = occupied[lo[0] - w0[0]:hi[0] - w0[0], lo[1] - w0[1]:hi[1] - w0[1]]
        ci, cj = np.nonzero(window)
        keys = (ci + lo[0]) * self.shape[1] + (cj + lo[1])
        at = np.minimum(np.searchsorted(self.keys, keys), len(self.keys) - 1)
        hit = at[self.keys[at] == keys]          # the window's cells that hold map points
        first, count = self.first[hit], self.count[hit]
        total = int(count.sum())
        if total == 0:
            return np.zeros((0, 3))
        offsets = np.repeat(first - np.concatenate([[0], np.cumsum(count)[:-1]]), count)
        return self.points[offsets + np.arange(total)]


def search_starts(index: MapIndex, scan: np.ndarray, guess: np.ndarray, spread_xy: float, spread_yaw: float,
                  count: int = SEARCH_REFINED) -> tuple[list[np.ndarray], int]:
    """Correlative search around ``guess``: every start pose on a grid of +-``spread_xy`` (steps of
    ``SEARCH_CELL``) and +-``spread_yaw`` (steps of ``SEARCH_YAW_STEP``) is scored by the scan points
    above the ground that fall in a map cell (occupancy grid of ``SEARCH_CELL``, grown by a cell in x
    and y). Returns the ``count`` best starts, no two within 0.5 m and 0.1 rad of each other (the
    guess itself when the scan or the map holds no structure), and the number of starts scored."""
    height = scan[:, 2] + guess[2, 3]
    high = scan[(height > STRUCTURE_HEIGHT[0]) & (height < STRUCTURE_HEIGHT[1])
                & (np.hypot(scan[:, 0], scan[:, 1]) <= SEARCH_RANGE)]
    kxy = int(round(spread_xy / SEARCH_CELL))
    yaws = np.arange(-spread_yaw, spread_yaw + 1e-9, SEARCH_YAW_STEP) if spread_yaw > 0 else np.zeros(1)
    if len(high) < 10:
        return [np.array(guess, dtype=float)], 1
    yaw0 = yaw_of(guess)
    # the map near the scan placed at each heading (far points sweep metres between headings)
    placed = np.concatenate([high[:, :2] @ se2(0.0, 0.0, yaw0 + dyaw)[:2, :2].T + guess[:2, 3] for dyaw in yaws])
    sweep = float(np.max(np.hypot(high[:, 0], high[:, 1]))) * SEARCH_YAW_STEP / 2
    near = index.near(placed, (kxy + 2) * SEARCH_CELL + sweep)
    near = near[(near[:, 2] > STRUCTURE_HEIGHT[0] - SEARCH_CELL) & (near[:, 2] < STRUCTURE_HEIGHT[1] + SEARCH_CELL)]
    if len(near) == 0:
        return [np.array(guess, dtype=float)], 1
    lo = near.min(axis=0) - (kxy + 2) * SEARCH_CELL
    ijk = np.floor((near - lo) / SEARCH_CELL).astype(np.int64)
    shape = tuple(ijk.max(axis=0) + kxy + 3)
    seen = np.zeros(shape, dtype=bool)
    seen[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
    occupied = seen.copy()                      # grown by a cell in x and y: half a cell of tolerance
    occupied[1:] |= seen[:-1]
    occupied[:-1] |= seen[1:]
    occupied[:, 1:] |= seen[:, :-1]
    occupied[:, :-1] |= seen[:, 1:]
    k = np.arange(-kxy, kxy + 1)
    kx, ky = (a.ravel() for a in np.meshgrid(k, k, indexing="ij"))
    iz = np.floor((high[:, 2] + guess[2, 3] - lo[2]) / SEARCH_CELL).astype(np.int64)
    keep = (iz >= 0) & (iz < shape[2])
    high, iz = high[keep], iz[keep]
    scores = np.zeros((len(yaws), len(kx)), dtype=np.int64)
    for a, dyaw in enumerate(yaws):
        xy = high[:, :2] @ se2(0.0, 0.0, yaw0 + dyaw)[:2, :2].T + guess[:2, 3]
        ij = np.floor((xy - lo[:2]) / SEARCH_CELL).astype(np.int64)
        ix, iy = ij[:, 0] + kx[:, None], ij[:, 1] + ky[:, None]          # (starts, points)
        inside = (ix >= 0) & (ix < shape[0]) & (iy >= 0) & (iy < shape[1])
        hit = occupied[np.clip(ix, 0, shape[0] - 1), np.clip(iy, 0, shape[1] - 1), iz]
        scores[a] = np.count_nonzero(hit & inside, axis=1)
    picked: list[tuple[float, float, float]] = []
    for flat in np.argsort(scores.ravel(), kind="stable")[::-1]:
        a, b = divmod(int(flat), len(kx))
        dx, dy, dyaw = kx[b] * SEARCH_CELL, ky[b] * SEARCH_CELL, float(yaws[a])
        if all(math.hypot(dx - p[0], dy - p[1]) > 0.5 or abs(dyaw - p[2]) > 0.1 for p in picked):
            picked.append((dx, dy, dyaw))
            if len(picked) == count:
                break
    starts = [se2(guess[0, 3] + dx, guess[1, 3] + dy, yaw0 + dyaw, guess[2, 3]) for dx, dy, dyaw in picked]
    return starts, int(scores.size)


class NdtMatcher:
    """Register scans against a fixed map, predicting each guess from the last two poses."""

    def __init__(self, map_cloud: o3d.geometry.PointCloud, config: NdtConfig = NdtConfig()):
        self.map = map_cloud
        self.config = config
        self._index = MapIndex(voxel_downsample(np.asarray(map_cloud.points), config.map_voxel))
        self.last: np.ndarray | None = None
        self.last_t: float | None = None
        self.velocity = np.eye(4)
        """Motion per second as a transform (constant velocity prediction)."""
        self.tracking = False
        """The last scan matched and its velocity is known: the next guess is good."""
        self.searching = False
        """The next match searches the neighbourhood of the initial pose (``initialise(search=True)``)."""

    def initialise(self, transform: np.ndarray, t: float | None = None, search: bool = False) -> None:
        """Start from ``transform``; with ``search`` the first good match searches its neighbourhood
        (``config.search_xy``, ``config.search_yaw``): an initial pose from a person or a GNSS fix."""
        self.last = np.array(transform, dtype=float)
        self.last_t = t
        self.velocity = np.eye(4)
        self.tracking = False
        self.searching = bool(search) and self.config.searches

    def target(self, guess: np.ndarray, scan: np.ndarray, reach: float) -> o3d.geometry.PointCloud:
        """The map points within ``reach`` (in x, y) of some point of the sensor-frame ``scan``
        placed at ``guess`` (and a few more: whole cells of the map index)."""
        placed = scan[:, :2] @ guess[:2, :2].T + guess[:2, 3]
        return to_cloud(self._index.near(placed, reach))

    def predict(self, t: float | None) -> np.ndarray:
        if self.last is None:
            raise RuntimeError("NdtMatcher: not initialised")
        if t is None or self.last_t is None or t <= self.last_t:
            return self.last.copy()
        dt = t - self.last_t
        # scale the per-second SE(2) motion by dt (small-motion approximation)
        v = self.velocity
        dyaw = yaw_of(v) * dt
        step = se2(v[0, 3] * dt, v[1, 3] * dt, dyaw)
        return self.last @ step

    def match(self, scan: np.ndarray, t: float | None = None, guess: np.ndarray | None = None) -> MatchResult:
        """Register one sensor-frame scan ``(n, 3)``; the state advances only on a good match."""
        c = self.config
        start = time.perf_counter()
        tracking = (guess is None and self.tracking and t is not None and self.last_t is not None
                    and 0.0 < t - self.last_t <= c.tracking_gap)
        self.tracking = False        # until this match succeeds
        guess_given = guess
        guess = self.predict(t) if guess is None else np.asarray(guess, dtype=float)
        r = np.hypot(scan[:, 0], scan[:, 1]) if len(scan) else np.zeros(0)
        pts = voxel_downsample(scan[(r <= c.max_range) & (r > 0.5)], c.scan_voxel)
        if len(pts) < c.min_points:
            return MatchResult(guess, 0.0, math.inf, False, f"only {len(pts)} points after filtering",
                               time.perf_counter() - start, len(pts), guess=guess)
        source = to_cloud(pts)
        cells = c.cells[-1:] if tracking else c.cells
        lost = (c.search_after > 0 and c.searches and t is not None and self.last_t is not None
                and t - self.last_t > c.search_after)
        searching = (self.searching or lost) and guess_given is None
        searched, note, limit, floor = 0, "", c.max_correction, c.min_fitness
        if searching:
            starts, searched = search_starts(self._index, pts, guess, c.search_xy, c.search_yaw)
            runs = [self._register(source, self.target(s, pts, 2.0 * max(cells) + c.target_margin), s, cells)
                    for s in starts]
            transform, result = max(runs, key=lambda run: run[1].fitness)
            others = [r.fitness for t_, r in runs if not _same_pose(t_, transform)]
            runner_up = max(others, default=0.0)
            note = f" (searched {searched} poses, " + (f"runner-up fitness {runner_up:.2f})" if others else
                                                         "every start refined converged to it)")
            limit = math.hypot(c.search_xy, c.search_xy) + c.max_correction
            floor = max(c.min_fitness, c.search_min_fitness)
        else:
            target = self.target(guess, pts, 2.0 * max(cells) + c.target_margin)
            transform, result = self._register(source, target, guess, cells)
        seconds = time.perf_counter() - start
        jump = float(np.linalg.norm(transform[:2, 3] - guess[:2, 3]))
        done = dict(points=len(pts), passes=len(cells), searched=searched, guess=guess)
        if not np.all(np.isfinite(transform)):
            return MatchResult(guess, 0.0, math.inf, False, "non-finite transform", seconds, **done)
        if result.fitness < floor:
            return MatchResult(transform, result.fitness, result.inlier_rmse, False,
                               f"fitness {result.fitness:.2f} < {floor}{note}", seconds, **done)
        if jump > limit:
            return MatchResult(transform, result.fitness, result.inlier_rmse, False,
                               f"correction {jump:.2f} m > {limit:.3g} m{note}", seconds, **done)
        if searching and runner_up > result.fitness - SEARCH_AMBIGUITY:
            return MatchResult(transform, result.fitness, result.inlier_rmse, False,
                               f"ambiguous: another pose fits almost as well ({runner_up:.2f} vs "
                               f"{result.fitness:.2f}; searched {searched} poses)", seconds, **done)
        self.searching = False
        if searching or jump > MOTION_CORRECTION * c.max_correction:
            # converged from a poor guess: the jump is the guess's error, not motion, and as a velocity
            # it would throw the next guesses off by as much again (seen: a pose 1.2 m off converged,
            # then diverged to 3.7 m); predict no motion until two matches agree again
            self.velocity = np.eye(4)
        elif self.last is not None and t is not None and self.last_t is not None and t > self.last_t:
            delta = np.linalg.inv(self.last) @ transform
            dt = t - self.last_t
            self.velocity = se2(delta[0, 3] / dt, delta[1, 3] / dt, yaw_of(delta) / dt)
            self.tracking = True
        self.last, self.last_t = transform, t
        return MatchResult(transform, result.fitness, result.inlier_rmse, True, "ok" + note, seconds, source=pts,
                           **done)

    def _register(self, source, target, start: np.ndarray, cells) -> tuple[np.ndarray, object]:
        """NDT from ``start``, one pass per cell size: (transform, open3d's last result)."""
        transform, result = start, None
        for voxel in cells:
            option = _REG.NormalDistributionsTransformOption(voxel_size=voxel, max_iteration=self.config.max_iterations)
            try:
                result = _REG.registration_ndt(source, target, option, transform)
            except RuntimeError:
                # open3d refuses a target too sparse for one NDT cell ("No target NDT voxels were
                # created"): a start off the map (a search's outer start); no fit, not a crash
                return start, NO_FIT
            transform = np.asarray(result.transformation)
        return transform, result


NO_FIT = types.SimpleNamespace(fitness=0.0, inlier_rmse=math.inf)
"""The result of a registration open3d could not run (it is rejected on its fitness)."""


def _same_pose(a: np.ndarray, b: np.ndarray) -> bool:
    """Two lidar poses within 0.3 m and 0.05 rad: one minimum (the search's distinct starts that
    converged to it)."""
    return (float(np.hypot(*(a[:2, 3] - b[:2, 3]))) <= 0.3
            and abs(math.remainder(yaw_of(a) - yaw_of(b), 2 * math.pi)) <= 0.05)


def build_map(scans, config: NdtConfig = NdtConfig(), map_voxel: float = 0.2,
              keyframe_distance: float = 1.0):
    """NDT mapping: register each scan against the map built so far, then add it.

    ``scans`` yields ``(scan_xyz, odometry_delta)``: a sensor-frame scan and the motion of
    the lidar since the previous scan (wheel odometry), used as the initial guess. The first
    scan defines the map origin given by the first item's delta (its absolute pose). Returns
    ``(map_cloud, poses)`` with the registered lidar poses.
    """
    poses: list[np.ndarray] = []
    map_pts = None
    cloud = None
    last_key = None
    pose = None
    for scan, delta in scans:
        if pose is None:
            pose = np.asarray(delta, dtype=float)
        else:
            guess = pose @ delta
            matcher = NdtMatcher(cloud, config)
            result = matcher.match(scan, guess=guess)
            pose = result.transform if result.ok else guess
        poses.append(pose)
        if last_key is None or np.linalg.norm(pose[:2, 3] - last_key[:2, 3]) >= keyframe_distance:
            world = scan @ pose[:3, :3].T + pose[:3, 3]
            map_pts = world if map_pts is None else np.vstack([map_pts, world])
            map_pts = voxel_downsample(map_pts, map_voxel)
            cloud = to_cloud(map_pts)
            last_key = pose
    return cloud, poses
