"""Reference paths and the references the NMPC tracks.

Two ways of turning a path into an NMPC reference:

* ``lookahead`` - Algorithm 2 of the paper: find the nearest waypoint NP, compute
  ``lambda = L - L / (1 + error)`` with ``error`` the distance from the trailer axle to
  the current target, and use the single pose ``VM(NP + lambda)`` (lambda in metres
  along the path) as the reference of every stage.
* ``preview`` - the reference trajectory over the whole horizon: stage ``k`` gets the
  path pose ``k * dt * v_ref`` ahead of the nearest point, with the steady-state hitch
  angle and steering for the path's curvature there. This is the default (measured in
  the README).
"""

from __future__ import annotations

import bisect
import csv
import dataclasses
import math

import numpy as np

from pathlib import Path

from nmpc_planner.model import rates_numpy, steady_chain, steady_hitch, steady_steer, wrap_angle
from tt_common.errors import ConfigError
from tt_common.vehicle import VehicleParams

MIN_POINTS = 2000
MAX_SPACING = 0.1
"""Largest spacing [m] of a path's points: a path longer than ``MIN_POINTS`` of it gets more points
(a 5 km path at 2000 points would cut a right-angle corner by up to 0.9 m)."""
MAX_POINTS = 1_000_000
"""Most points of a path (100 km at :data:`MAX_SPACING`)."""


def point_count(length: float, points: int = MIN_POINTS) -> int:
    """Points for a path of ``length`` [m]: at least ``points`` and :data:`MIN_POINTS`, at most
    :data:`MAX_SPACING` apart up to :data:`MAX_POINTS`."""
    return max(int(points), MIN_POINTS, min(int(math.ceil(length / MAX_SPACING)) + 1, MAX_POINTS))


@dataclasses.dataclass
class ReferencePath:
    """A dense polyline with arc length, heading and curvature per point.

    ``points`` (K, 2) [m]; ``s`` (K,) cumulative arc length [m]; ``heading`` (K,) tangent
    direction of travel along increasing ``s`` [rad]; ``curvature`` (K,) [1/m], positive
    turning left with respect to the direction of increasing ``s``.
    """

    points: np.ndarray
    s: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    circle: tuple[float, float, float] | None = None
    """``(center_x, center_y, radius)`` when the path is a circular arc (made by :meth:`arc`)."""
    hitch: np.ndarray | None = None
    """(K,) hitch angle along a kinematically feasible path [rad], (K, N) with N trailers (see
    :meth:`from_trajectory`); None: the tracker uses the steady-state hitches of the curvature."""
    steer: np.ndarray | None = None
    """(K,) steering along a feasible path [rad], the feed-forward; None: steady state."""
    pace: np.ndarray | None = None
    """(K,) trailer-axle arc length per metre the tractor drives along a feasible path (its own timing,
    see :meth:`from_trajectory`); None: that of the steady turn at the path's hitch and steering."""

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @classmethod
    def arc(cls, center: tuple[float, float], radius: float, start_angle: float, end_angle: float,
            points: int = MIN_POINTS) -> "ReferencePath":
        """Circular arc from ``start_angle`` to ``end_angle`` [rad]: counter-clockwise when
        ``end_angle > start_angle``, clockwise when smaller."""
        n = point_count(abs(radius * (end_angle - start_angle)), points)
        ang = np.linspace(start_angle, end_angle, n)
        pts = np.column_stack([center[0] + radius * np.cos(ang), center[1] + radius * np.sin(ang)])
        sign = 1.0 if end_angle > start_angle else -1.0
        heading = ang + sign * math.pi / 2.0
        s = radius * np.abs(ang - ang[0])
        return cls(pts, s, heading, np.full(n, sign / radius),
                   circle=(float(center[0]), float(center[1]), float(radius)))

    @classmethod
    def from_waypoints(cls, waypoints: np.ndarray, points: int = MIN_POINTS) -> "ReferencePath":
        """Linear interpolation of (K, 2) waypoints, resampled to at least ``points`` points (more on a
        long path: see :func:`point_count`)."""
        wp, s_wp = polyline_arc(waypoints)
        pts, s = _resample(wp, s_wp, point_count(float(s_wp[-1]), points))
        d = np.gradient(pts, s, axis=0)
        heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        curvature = np.gradient(heading, s)
        # corners of a polyline are Dirac spikes in curvature: smooth over ~0.5 m, over the whole path
        # at most (a path of a micrometre would otherwise ask for a window of millions of points)
        width = max(1, min(int(0.5 / max(s[1] - s[0], 1e-9)), len(s)))
        kernel = np.ones(2 * width + 1) / (2 * width + 1)
        curvature = np.convolve(np.pad(curvature, width, mode="edge"), kernel, mode="valid")
        return cls(pts, s, heading, curvature)

    @classmethod
    def from_trajectory(cls, states: np.ndarray, steer: np.ndarray, points: int = MIN_POINTS,
                        pace: np.ndarray | None = None) -> "ReferencePath":
        """Path of the (last) trailer axle of a feasible trajectory (states (M+1, 3 + N), steering (M,)),
        resampled to at least ``points`` points, carrying its hitches ((K,) for one trailer, else (K, N))
        and steering. ``pace`` (M,): the trailer-axle distance per tractor metre of each step, the
        path's own :attr:`pace`."""
        states = np.asarray(states, float)
        path = cls.from_waypoints(states[:, :2], points)
        s_wp = polyline_lengths(states)
        s_wp *= path.length / max(s_wp[-1], 1e-9)
        steer_wp = np.append(np.asarray(steer, float), float(steer[-1]))
        if states.shape[1] == 4:
            path.hitch = np.interp(path.s, s_wp, states[:, 3])
        else:
            path.hitch = np.column_stack([np.interp(path.s, s_wp, h) for h in states[:, 3:].T])
        path.steer = np.interp(path.s, s_wp, steer_wp)
        if pace is not None:
            pace = np.asarray(pace, float)
            path.pace = np.interp(path.s, s_wp, np.append(pace, pace[-1]))
        return path

    # -- queries ---------------------------------------------------------------------
    def nearest(self, position: np.ndarray, hint: int | None = None, window: float = 5.0) -> int:
        """Index of the nearest path point; with ``hint``, searched within ``window`` metres
        of arc length around it (keeps the progress monotonic on routes that pass close to
        themselves)."""
        if hint is None:
            lo, hi = 0, len(self.s)
        else:
            lo = int(np.searchsorted(self.s, self.s[hint] - window))
            hi = int(np.searchsorted(self.s, self.s[hint] + window)) + 1
        d = np.hypot(self.points[lo:hi, 0] - position[0], self.points[lo:hi, 1] - position[1])
        return lo + int(np.argmin(d))

    def index_at(self, s: float) -> int:
        return min(int(np.searchsorted(self.s, s)), len(self.s) - 1)

    def distance_to(self, positions: np.ndarray) -> np.ndarray:
        """Exact distance of (K, 2) positions to the polyline [m], shape (K,)."""
        return polyline_distance(positions, self.points)


def polyline_lengths(points: np.ndarray) -> np.ndarray:
    """The arc length [m] at each point (K,) of the polyline through ``points`` (K, >= 2; x, y
    first), 0 at the first."""
    xy = np.asarray(points, dtype=float)[:, :2]
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])


def polyline_arc(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct points (K, 2) of a polyline, repeated ones dropped, and the arc length at each
    (K,) [m]; fewer than 2 distinct points raise ValueError."""
    wp = np.asarray(points, dtype=float)[:, :2]
    keep = np.concatenate([[True], np.hypot(*np.diff(wp, axis=0).T) > 1e-9])
    wp = wp[keep]
    if len(wp) < 2:
        raise ValueError("path needs at least 2 distinct points")
    return wp, polyline_lengths(wp)


def _resample(wp: np.ndarray, s_wp: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    s = np.linspace(0.0, s_wp[-1], n)
    return np.column_stack([np.interp(s, s_wp, wp[:, 0]), np.interp(s, s_wp, wp[:, 1])]), s


def resample_polyline(points: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points (n, 2) evenly spaced in arc length along a polyline (K, 2), and their arc
    length ``s`` (n,) [m]. Repeated points are dropped; fewer than 2 distinct ones raise ValueError."""
    return _resample(*polyline_arc(points), n)


def polyline_distance(positions: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance from each of (K, 2) ``positions`` to the (P, 2) ``polyline`` [m]."""
    pos = np.asarray(positions, float).reshape(-1, 2)
    a = polyline[:-1]
    ab = polyline[1:] - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    out = np.empty(len(pos))
    for i, p in enumerate(pos):
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / ab2, 0.0, 1.0)
        proj = a + t[:, None] * ab
        out[i] = np.sqrt(np.min(np.einsum("ij,ij->i", p - proj, p - proj)))
    return out


def unwrap_to(angle: np.ndarray | float, reference: float) -> np.ndarray:
    """Shift ``angle`` by multiples of 2 pi to lie within pi of ``reference``."""
    return reference + wrap_angle(np.asarray(angle) - reference)


def hitch_and_steer(path: ReferencePath, vehicle: VehicleParams, direction: int, hitch_max: float | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(K,) hitch and steering along ``path`` [rad], with respect to the vehicle heading: the path's own
    (a feasible trajectory), else the steady turn's at its curvature, the hitch within 0.95
    ``hitch_max`` when given (corners tighter than the vehicle can turn: aim at the limit)."""
    if path.hitch is not None and path.steer is not None:
        return path.hitch, path.steer
    if vehicle.n_trailers > 1:       # (K, N) hitches of the whole chain's steady turn
        chain = [steady_chain(direction * k, vehicle) for k in path.curvature]
        hitch = np.array([c[0] for c in chain])
        if hitch_max is not None:
            limits = np.asarray(hitch_max if np.ndim(hitch_max) else [hitch_max] * vehicle.n_trailers, float)
            hitch = np.clip(hitch, -0.95 * limits, 0.95 * limits)
        return hitch, np.array([c[1] for c in chain])
    hitch = np.array([steady_hitch(direction * k, vehicle) for k in path.curvature])
    if hitch_max is not None:
        hitch = np.clip(hitch, -0.95 * hitch_max, 0.95 * hitch_max)
    return hitch, np.array([steady_steer(h, vehicle) for h in hitch])


def speed_ratio(hitch: np.ndarray, steer: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """Speed of the trailer axle per unit tractor speed in the steady turn at ``hitch`` and ``steer``:
    ``cos(b) + M tan(d) / L1 sin(b)``. With N trailers (``hitch`` (K, N)): the product of each unit's
    ``cos(b_i) + M_i w_(i-1) / v_(i-1) sin(b_i)`` front to back."""
    hitch = np.asarray(hitch, float)
    if hitch.ndim == 2:     # the model's x rate at yaw 0 and unit tractor speed
        return np.array([rates_numpy(np.concatenate([[0.0, 0.0, 0.0], h]), np.array([1.0, d]), vehicle)[0]
                         for h, d in zip(hitch, steer)])
    return np.cos(hitch) + vehicle.hitch_offset * np.tan(steer) / vehicle.tractor_wheelbase * np.sin(hitch)


class PathTracker:
    """Turns a :class:`ReferencePath` into stage references for the NMPC.

    ``direction`` is +1 (forward, the vehicle faces along increasing ``s``) or -1
    (backward: the trailer leads, the vehicle faces against the direction of travel).
    """

    def __init__(self, path: ReferencePath, vehicle: VehicleParams, direction: int, horizon: int,
                 dt: float, speed: float, mode: str = "preview", lookahead_distance: float = 3.0,
                 hitch_max: float | None = None):
        self.path = path
        self.vehicle = vehicle
        self.direction = 1 if direction >= 0 else -1
        self.N = horizon
        self.dt = dt
        self.speed = speed
        self.mode = mode
        self.lookahead_distance = lookahead_distance
        self.index: int | None = None
        self.target_index: int | None = None
        self.run_through = False
        """The vehicle does not stop at the path's end (a caller's fixed speed, steering-only): the
        preview reference runs on past the end along its tangent instead of holding there."""
        self.transient = None
        """The planned transient that starts ``path`` (:class:`nmpc_planner.transient.Transient`), the
        :class:`~nmpc_planner.transient.TransientError` of a failed plan, or None (none was needed)."""
        self._hitch, self._steer = hitch_and_steer(path, vehicle, self.direction, hitch_max)
        self._speed_ratio = path.pace if path.pace is not None else speed_ratio(self._hitch, self._steer, vehicle)
        # plain lists for the stage loop of reference(): a bisect on a list is several times faster
        # than numpy's searchsorted on one scalar (same left-side index)
        self._s_list, self._ratio_list = path.s.tolist(), np.asarray(self._speed_ratio, float).tolist()

    def reset(self) -> None:
        self.index = None
        self.target_index = None

    def _pose(self, i: int | np.ndarray) -> np.ndarray:
        """Reference state (x, y, vehicle yaw, hitch_1, ..., hitch_N) at path index ``i``, or one row per
        index of an array."""
        yaw = self.path.heading[i] + (0.0 if self.direction > 0 else math.pi)
        if self._hitch.ndim == 2:
            return np.concatenate([np.stack([self.path.points[i, 0], self.path.points[i, 1], yaw], axis=-1),
                                   self._hitch[i]], axis=-1)
        return np.stack([self.path.points[i, 0], self.path.points[i, 1], yaw, self._hitch[i]], axis=-1)

    def progress(self, state: np.ndarray) -> int:
        """Update and return the nearest path index of the trailer axle."""
        self.index = self.path.nearest(state[:2], self.index)
        return self.index

    def remaining(self) -> float:
        """Arc length from the nearest point to the path end [m]."""
        return 0.0 if self.index is None else float(self.path.s[-1] - self.path.s[self.index])

    def reference(self, state: np.ndarray, stop: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Stage references ``ref`` (N+1, 4) and ``uref`` (N, 2) for the current state.

        ``stop`` (N+1,): the farthest arc length [m] stage k's reference may reach (``inf``: free),
        e.g. short of where a moving obstacle will block the path at that stage's time (preview
        mode only). The reference never goes back; where it is held, its speed is zero."""
        i0 = self.progress(state)
        if self.mode == "lookahead":
            return self._lookahead_reference(state, i0)
        # the reference advances at the trailer-axle speed that the tractor speed produces
        s_k = np.empty(self.N + 1)
        idx = np.empty(self.N + 1, dtype=int)
        pace = np.ones(self.N)
        s_list, ratio, last = self._s_list, self._ratio_list, len(self._s_list) - 1
        s_k[0], idx[0] = s_list[i0], i0
        s, i, per_stage = s_list[i0], i0, self.speed * self.dt
        for k in range(1, self.N + 1):
            step = per_stage * ratio[i]
            s_next = s + step
            if stop is not None and s_next > stop[k]:
                s_next = max(s, float(stop[k]))
                pace[k - 1] = (s_next - s) / step if step > 0 else 0.0
            s, i = s_next, min(bisect.bisect_left(s_list, s_next), last)
            s_k[k], idx[k] = s, i
        ref = self._pose(idx)
        end = self.path.s[-1]
        if self.run_through and s_k[-1] > end:
            beyond = np.maximum(s_k - end, 0.0)
            heading = self.path.heading[-1]
            ref[:, 0] += beyond * math.cos(heading)
            ref[:, 1] += beyond * math.sin(heading)
            moving = pace
        else:
            moving = (s_k[:-1] < end).astype(float) * pace
        ref[:, 2] = np.unwrap(unwrap_to(ref[:, 2], float(state[2])))
        uref = np.column_stack([self.direction * self.speed * moving, self._steer[idx[:-1]]])
        return ref, uref

    def _lookahead_reference(self, state: np.ndarray, i0: int) -> tuple[np.ndarray, np.ndarray]:
        if self.target_index is None:
            error = 0.0
        else:
            error = float(np.hypot(*(self.path.points[self.target_index] - state[:2])))
        L = self.lookahead_distance
        lam = L - L / (1.0 + error)
        # lambda -> 0 when the vehicle sits on its target; the fixed point error = L - 1 is
        # stable, so start from there rather than from the unstable fixed point at 0
        if self.target_index is None:
            lam = L - 1.0
        target = self.path.index_at(self.path.s[i0] + lam)
        self.target_index = max(target, self.target_index or 0)
        pose = self._pose(self.target_index)
        pose[2] = float(unwrap_to(pose[2], float(state[2])))
        ref = np.tile(pose, (self.N + 1, 1))
        at_end = self.target_index >= len(self.path.s) - 1
        uref = np.tile([0.0 if at_end else self.direction * self.speed, self._steer[self.target_index]], (self.N, 1))
        return ref, uref


def rounded_rectangle(x0: float, y0: float, x1: float, y1: float, radius: float, spacing: float = 0.1,
                      start: tuple[float, float] | None = None) -> np.ndarray:
    """Closed counter-clockwise loop around a rectangle with quarter-circle corners, (K, 2).

    Straight sides and exact arcs (the shape of a yard's lane loop); points every
    ``spacing`` metres, starting at the middle of the bottom side or at the loop point
    nearest ``start``. The last point closes on the first.
    """
    if not 0 < radius <= min(x1 - x0, y1 - y0) / 2:
        raise ValueError(f"radius {radius} does not fit the rectangle")
    corners = [(x1 - radius, y0 + radius, -math.pi / 2), (x1 - radius, y1 - radius, 0.0),
               (x0 + radius, y1 - radius, math.pi / 2), (x0 + radius, y0 + radius, math.pi)]
    pieces = []
    for cx, cy, a0 in corners:
        ang = np.linspace(a0, a0 + math.pi / 2, max(2, int(math.pi / 2 * radius / spacing)))
        pieces.append(np.column_stack([cx + radius * np.cos(ang), cy + radius * np.sin(ang)]))
    ring = np.vstack(pieces + [pieces[0][:1]])
    # resample uniformly along the ring (the straight sides are the chords between the arcs)
    s = polyline_lengths(ring)
    s_new = np.arange(0.0, s[-1], spacing)
    pts = np.column_stack([np.interp(s_new, s, ring[:, 0]), np.interp(s_new, s, ring[:, 1])])
    mid = np.array([(x0 + x1) / 2, y0]) if start is None else np.asarray(start, float)
    k = int(np.argmin(np.hypot(*(pts - mid).T)))
    pts = np.roll(pts, -k, axis=0)
    return np.vstack([pts, pts[:1]])


def read_waypoint_file(path: Path, where: str) -> np.ndarray:
    """CSV of ``x, y[, yaw, direction]`` rows (a header row is allowed) -> (K, 2) points."""
    if not path.is_file():
        raise ConfigError(f"{where}: no such file {str(path)!r}")
    rows = []
    with path.open(newline="", encoding="utf-8") as fh:
        for line_no, row in enumerate(csv.reader(fh), start=1):
            if not row or row[0].strip().startswith("#"):
                continue
            try:
                values = [float(v) for v in row[:2]]
            except ValueError:
                if line_no == 1:
                    continue  # header
                raise ConfigError(f"{path}:{line_no}: expected numbers x, y, got {row!r}") from None
            if len(values) < 2:
                raise ConfigError(f"{path}:{line_no}: expected x, y, got {row!r}")
            if not all(math.isfinite(v) for v in values):
                raise ConfigError(f"{path}:{line_no}: waypoint is not finite: {row!r}")
            rows.append(values)
    return _check_waypoints(np.array(rows, dtype=float).reshape(-1, 2), str(path))


def _check_waypoints(points: np.ndarray, where: str) -> np.ndarray:
    if len(points) < 2:
        raise ConfigError(f"{where}: a path needs at least 2 waypoints, got {len(points)}")
    if not np.all(np.isfinite(points)):
        raise ConfigError(f"{where}: waypoints must be finite")
    if np.all(np.hypot(*(points - points[0]).T) < 1e-9):
        raise ConfigError(f"{where}: waypoints must not all be the same point")
    return points
