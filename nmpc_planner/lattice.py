"""Manoeuvre search: a hybrid A* over the vehicle's whole state, forward and in reverse, any number of
direction changes (cusps), every hitch within its bound and the body clear of every obstacle.

The search runs over states ``(x, y, yaw, hitch_1, ..., hitch_N)`` of the last trailer's axle. Its
motion primitives are defined on the first hitch: one primitive drives the tractor
:attr:`SearchGrid.primitive_length` metres (forward or in reverse) while the first hitch moves
linearly from one bin of the hitch lattice (:attr:`SearchGrid.hitch_step` apart, within the route's
hitch bound) to a bin up to :data:`HITCH_STEPS` away. The steering that does so follows in closed
form from the model (``tan(steer) / L1 = (dir * rate + sin(h) / L) / (1 + M cos(h) / L)``), so the
first hitch lands on its bin exactly: positions and headings stay continuous (hybrid A*), the first
hitch is a true lattice. The hitches behind it follow their own dynamics and are snapped to their
nearest bin. A primitive is kept only where the steering stays within the route's steering bound and
rate, and every hitch within its bound, all along it. Primitives depend on the hitches only (the model
is invariant to translation and rotation), so they are integrated once per hitch bin, in the frame of
the trailer axle, with the covering circles of every body at each sample, and cached per vehicle.

A node is kept per cell of :attr:`SearchGrid.resolution` metres, :attr:`SearchGrid.headings` headings
and one hitch bin per trailer. A step costs the tractor's travel, times ``search_reverse_cost`` in
reverse, plus ``search_cusp_cost`` at every change of direction and a little for every change of the
hitch's rate (smooth routes first). The heuristic is the larger of the trailer axle's shortest
distance to the goal around the obstacles (a grid wavefront, the axle kept half the body width off
every obstacle) and the heading change left over the axle's tightest curvature at the hitch bound;
both are lower bounds of the tractor travel left (for on-axle hitches), weighted by
:data:`HEURISTIC_WEIGHT`. Collision checks test every covering circle of every body at every sample
(one per :data:`SAMPLE_SPACING` of travel) against the obstacles, with the safety margin and
:data:`SEARCH_MARGIN`; the trailer axle stays inside the position box (as in the OCP).

The search ends at the first node within :data:`GOAL_POSITION_CELLS` cells and :data:`GOAL_HEADING_BINS`
heading bins of the goal pose (the route optimisation then ends each segment exactly on its pose),
when every reachable state has been explored (the goal is not reachable at this resolution), or at
its wall-time budget (``search_time``). The last two raise :class:`nmpc_planner.route.NoRouteError`
with the reason.

Pure Python and numpy: no rclpy, no CasADi.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import time

import numpy as np

from nmpc_planner.model import chain_curvature, rates_arrays
from nmpc_planner.ocp import body_circle_centres, circle_list, obstacle_clearances
from nmpc_planner.route import NoRouteError
from nmpc_planner.trajopt import route_hitch_bounds, route_steer_bound, route_steer_rate
from tt_common.vehicle import VehicleParams

HITCH_STEPS = 4
"""A primitive moves the first hitch by at most this many bins."""
PRIMITIVE_CELLS = 3.0
"""A primitive drives the tractor this many cells of the position grid (1.5 m at 0.5 m cells)."""
SAMPLE_SPACING = 0.25
"""Tractor travel between the samples of a primitive that are collision-checked and returned [m]."""
SUBSTEP = 0.05
"""Integration step of the primitives [m of tractor travel] (RK4)."""
SEARCH_MARGIN = 0.1
"""The search wants every covering circle this much beyond the safety margin off every obstacle [m]
(the route optimisation asks for 0.2 m, softly). Inside that margin a step costs
:data:`MARGIN_COST` per metre it lacks; a circle that touches an obstacle is never taken."""
MARGIN_COST = 50.0
"""Cost [m of travel] per metre of margin a step lacks (a soft margin, as in the OCP)."""
HEURISTIC_WEIGHT = 3.0
"""Weight of the heuristic (weighted A*): found sooner, at most this many times the cheapest route."""
SMOOTH_COST = 0.1
"""Cost [m] per bin of change of the hitch's rate between two primitives."""
GOAL_POSITION_CELLS = 1.0
"""The search ends within this many cells of the goal position ..."""
GOAL_HEADING_BINS = 1.5
"""... and this many heading bins of its yaw."""
HITCH_KEY_BINS = 3
"""The closed set keeps one node per cell, heading and this many neighbouring hitch bins (per trailer):
the node keeps its own bin, the set does not tell neighbouring hitches apart."""
CHECK_EVERY = 32
"""Expansions between two looks at the clock."""
HEURISTIC_CELLS = 40000
"""Most cells of the heuristic's distance grid (its cells grow on a large position box)."""
WAVEFRONT_MAX_SWEEPS = 5000


@dataclasses.dataclass(frozen=True)
class SearchGrid:
    """The resolution of the search (from ``planner.search_*``)."""

    resolution: float
    """Cell of the position grid [m]."""
    headings: int
    """Heading bins over a full turn."""
    hitch_step: float
    """Spacing of the hitch bins [rad]."""
    cusp_cost: float
    """Cost of a change of direction [m of travel]."""
    reverse_cost: float
    """Cost factor of reversing travel."""
    time_budget: float
    """Wall-time budget [s]."""

    @property
    def primitive_length(self) -> float:
        return PRIMITIVE_CELLS * self.resolution

    @classmethod
    def from_settings(cls, settings, finer: int = 1) -> "SearchGrid":
        """The grid of ``planner.search_*``; ``finer`` k: k times finer in position, heading and hitch."""
        return cls(settings.search_resolution / finer, settings.search_headings * finer,
                   settings.search_hitch_step / finer, settings.search_cusp_cost, settings.search_reverse_cost,
                   settings.search_time)


@dataclasses.dataclass
class Primitives:
    """The primitives from one combination of hitch bins (or one continuous start), in the frame of the
    trailer axle at the origin heading +x. P primitives, S samples each (the start first)."""

    end: np.ndarray
    """(P, 3) pose of the trailer axle at the end."""
    end_code: np.ndarray
    """(P,) hitch-bin code at the end."""
    end_hitch: np.ndarray
    """(P, N) hitches at the end (bin centres)."""
    samples: np.ndarray
    """(P, S, 3 + N) states along the primitive."""
    steer: np.ndarray
    """(P, S - 1) steering over each sample interval [rad]."""
    circles: np.ndarray
    """(P, (S - 1) C, 2) centres of the covering circles at the samples after the start."""
    direction: np.ndarray
    """(P,) +1 forward, -1 reversing."""
    rate: np.ndarray
    """(P,) bins the first hitch moves (signed)."""
    cost: np.ndarray
    """(P,) travel cost (reversing weighted)."""
    length: float
    """Tractor travel of every primitive [m]."""


class PrimitiveTable:
    """The primitives of one vehicle and grid, integrated per hitch-bin combination when first needed."""

    def __init__(self, vehicle: VehicleParams, grid: SearchGrid, hitch_bound: tuple[float, ...],
                 steer_bound: float, rate_per_m: float, circles):
        self.vehicle, self.grid = vehicle, grid
        self.bounds = np.asarray(hitch_bound, float)
        self.steer_bound, self.rate_per_m = steer_bound, rate_per_m
        self.n = vehicle.n_trailers
        self.kmax = [int(math.floor(b / grid.hitch_step + 1e-9)) for b in self.bounds]
        self.sizes = [2 * k + 1 for k in self.kmax]
        self.strides = [int(np.prod(self.sizes[i + 1:])) for i in range(self.n)]
        self.circles = circles
        self.radii = np.array([r for _, _, r in circles])
        self._cache: dict[int, Primitives] = {}

    def code(self, bins) -> int:
        return int(sum((int(k) + km) * st for k, km, st in zip(bins, self.kmax, self.strides)))

    def bins(self, code: int) -> list[int]:
        out = []
        for km, st, size in zip(self.kmax, self.strides, self.sizes):
            out.append((code // st) % size - km)
        return out

    def of_code(self, code: int) -> Primitives:
        prims = self._cache.get(code)
        if prims is None:
            hitch = np.array(self.bins(code), float) * self.grid.hitch_step
            prims = self._cache[code] = self.build(hitch, self.bins(code)[0])
        return prims

    def build(self, hitch: np.ndarray, first_bin: int | None = None) -> Primitives:
        """The primitives from ``hitch`` (N,): to the first hitch's bins within :data:`HITCH_STEPS` of
        ``first_bin`` (a continuous start: of its nearest bin), both directions."""
        g, veh = self.grid, self.vehicle
        k0 = int(round(hitch[0] / g.hitch_step)) if first_bin is None else first_bin
        targets = [k for k in range(k0 - HITCH_STEPS, k0 + HITCH_STEPS + 1) if abs(k) <= self.kmax[0]]
        if not targets:         # a start beyond the bound: towards it
            targets = [int(math.copysign(self.kmax[0], hitch[0]))]
        dirs = np.repeat([1.0, -1.0], len(targets))
        kt = np.tile(np.array(targets, float), 2)
        # and at full lock either way, both directions: the sharpest swerve (the first hitch then snaps
        # to its nearest bin at the end)
        dirs = np.concatenate([dirs, [1.0, 1.0, -1.0, -1.0]])
        lock = np.concatenate([np.full(len(kt), np.nan), [self.steer_bound, -self.steer_bound] * 2])
        locked = np.isfinite(lock)
        kt = np.concatenate([kt, np.zeros(4)])
        length = g.primitive_length
        n_sub = max(1, int(math.ceil(length / SUBSTEP)))
        ds = length / n_sub
        every = max(1, int(round(SAMPLE_SPACING / ds)))
        P = len(dirs)
        rate = (kt * g.hitch_step - hitch[0]) / length
        first = veh.trailers[0]
        L, M, L1 = first.length, first.hitch_offset, veh.tractor_wheelbase
        state = [np.zeros(P), np.zeros(P), np.zeros(P)] + [np.full(P, h) for h in hitch]
        ok = np.ones(P, bool)
        samples, steers = [np.column_stack(state)], []
        prev = None
        for i in range(n_sub):
            h1 = state[3]
            t = (dirs * rate + np.sin(h1) / L) / (1.0 + M * np.cos(h1) / L)
            steer = np.where(locked, lock, np.arctan(L1 * t))
            ok &= np.abs(steer) <= self.steer_bound + 1e-12
            if prev is not None:
                ok &= np.abs(steer - prev) <= self.rate_per_m * ds + 1e-9
            prev = steer
            state = _rk4(state, dirs, steer, ds, veh)
            if (i + 1) % every == 0 or i == n_sub - 1:
                samples.append(np.column_stack(state))
                steers.append(steer)
            ok &= ~locked | (np.abs(state[3]) <= self.bounds[0] + 1e-9)
            if self.n > 1:
                rear = np.column_stack(state[4:])
                ok &= np.all(np.abs(rear) <= self.bounds[1:] + 1e-9, axis=1)
        kt = np.where(locked, np.clip(np.round(state[3] / g.hitch_step), -self.kmax[0], self.kmax[0]), kt)
        samples = np.stack(samples, axis=1)                     # (P, S, 3 + N)
        end_hitch = np.empty((P, self.n))
        end_hitch[:, 0] = kt * g.hitch_step
        samples[:, -1, 3] = end_hitch[:, 0]
        codes = np.zeros(P, int)
        for j in range(self.n):
            if j == 0:
                kj = kt.astype(int)
            else:
                kj = np.clip(np.round(samples[:, -1, 3 + j] / g.hitch_step).astype(int), -self.kmax[j], self.kmax[j])
                end_hitch[:, j] = kj * g.hitch_step
            codes += (kj + self.kmax[j]) * self.strides[j]
        sel = np.flatnonzero(ok)
        samples = samples[sel]
        S = samples.shape[1]
        flat = samples[:, 1:].reshape(-1, samples.shape[2]).T
        centres = body_circle_centres(flat, veh, self.circles, lib=np)
        circles = np.stack([np.stack([cx, cy], axis=-1) for cx, cy, _ in centres], axis=1)   # (P (S-1), C, 2)
        circles = circles.reshape(len(sel), (S - 1) * len(self.circles), 2)
        cost = np.where(dirs[sel] > 0, 1.0, g.reverse_cost) * length
        return Primitives(samples[:, -1, :3].copy(), codes[sel], end_hitch[sel], samples,
                          np.stack(steers, axis=1)[sel], circles, dirs[sel].astype(int),
                          (kt[sel] - k0).astype(int), cost, length)


def _rk4(state, dirs, steer, h, vehicle):
    control = (dirs, steer)

    def f(x):
        return rates_arrays(x, control, vehicle)

    k1 = f(state)
    k2 = f([s + 0.5 * h * k for s, k in zip(state, k1)])
    k3 = f([s + 0.5 * h * k for s, k in zip(state, k2)])
    k4 = f([s + h * k for s, k in zip(state, k3)])
    return [s + h / 6.0 * (a + 2 * b + 2 * c + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4)]


_TABLES: dict[tuple, PrimitiveTable] = {}


def primitive_table(vehicle: VehicleParams, settings, grid: SearchGrid) -> PrimitiveTable:
    """The cached :class:`PrimitiveTable` of this vehicle, grid and limits (the route optimisation's)."""
    bounds = route_hitch_bounds(settings, vehicle)
    steer_bound, rate = route_steer_bound(settings), route_steer_rate(settings)
    circles = circle_list(vehicle, settings.tractor_circles, settings.trailer_circles)
    key = (dataclasses.astuple(vehicle), grid.resolution, grid.headings, grid.hitch_step, grid.reverse_cost,
           bounds, steer_bound, rate, tuple(circles))
    table = _TABLES.get(key)
    if table is None:
        if len(_TABLES) > 16:
            _TABLES.clear()
        table = _TABLES[key] = PrimitiveTable(vehicle, grid, bounds, steer_bound, rate, circles)
    return table


@dataclasses.dataclass
class SearchSegment:
    """One part of the route found, driven in one direction."""

    direction: int
    states: np.ndarray
    """(K, 3 + N) states along it, one per :data:`SAMPLE_SPACING` of tractor travel."""
    steer: np.ndarray
    """(K - 1,) steering between them [rad]."""
    travel: float
    """Tractor travel [m]."""


@dataclasses.dataclass
class SearchResult:
    segments: list[SearchSegment]
    expansions: int
    time_s: float
    cost: float

    @property
    def cusps(self) -> int:
        return len(self.segments) - 1


def _wavefront(free: np.ndarray, goal: tuple[int, int], cell: float) -> np.ndarray:
    """Shortest 8-connected distance [m] from the goal cell over the ``free`` cells (inf elsewhere)."""
    dist = np.full(free.shape, np.inf)
    dist[goal] = 0.0
    diag = math.sqrt(2.0) * cell
    for _ in range(WAVEFRONT_MAX_SWEEPS):
        new = dist.copy()
        for dx, dy, c in ((1, 0, cell), (-1, 0, cell), (0, 1, cell), (0, -1, cell),
                          (1, 1, diag), (1, -1, diag), (-1, 1, diag), (-1, -1, diag)):
            src = dist[max(0, -dx):dist.shape[0] - max(0, dx), max(0, -dy):dist.shape[1] - max(0, dy)]
            dst = new[max(0, dx):, max(0, dy):][:src.shape[0], :src.shape[1]]
            np.minimum(dst, src + c, out=dst)
        new[~free] = np.inf
        new[goal] = 0.0
        if np.array_equal(new, dist):
            break
        dist = new
    return dist


TABLE_CELL = 0.5
"""Cell of the cost-to-go table [m]."""
TABLE_EXTENT = 24.0
"""The table covers goals within this of the axle, in x and y [m]; beyond, the distance bounds only."""
TABLE_CURVATURE_FACTOR = 1.0
"""The table's vehicle turns this much tighter than the trailer axle's steady bound: the table knows
nothing of the distance the hitch needs to build a turn up, and a vehicle that turns at once reaches
poses the trailer reaches only later; tighter, the table stays below the cost of the real routes."""
TABLE_CURVATURES = (-1.0, -0.5, 0.0, 0.5, 1.0)
"""Curvatures of the table's motions, as fractions of the tightest."""


class CostTable:
    """Cost-to-go without obstacles of the trailer axle as a vehicle of bounded curvature (the axle's
    tightest at the hitch bound), forward, in reverse or both, over relative poses ``(dx, dy, dyaw)``
    to the goal: value iteration over a grid of :data:`TABLE_CELL` and the search's headings, one per
    vehicle, grid and directions (cached). It is what makes a goal behind, a half turn or a bay
    beside the start cheap to find: the distance alone points the search the wrong way."""

    def __init__(self, kappa: float, grid: SearchGrid, directions: tuple[int, ...]):
        n = int(round(TABLE_EXTENT / TABLE_CELL))
        self.n, self.cell, self.headings = n, TABLE_CELL, grid.headings
        size = 2 * n + 1
        H = grid.headings
        dth = 2.0 * math.pi / H
        V = np.full((H, size, size), np.inf, np.float32)
        # zero on the search's goal region: within its position and heading tolerances
        r = GOAL_POSITION_CELLS * grid.resolution
        ij = np.arange(size) - n
        near = np.hypot(*np.meshgrid(ij * TABLE_CELL, ij * TABLE_CELL, indexing="ij")) <= r
        for k in range(-int(GOAL_HEADING_BINS), int(GOAL_HEADING_BINS) + 1):
            V[k % H][near] = 0.0
        ell = grid.primitive_length
        motions = []
        for d in directions:
            for frac in TABLE_CURVATURES:
                k = frac * kappa
                turn = d * ell * k
                if abs(k) < 1e-9:
                    lx, ly = d * ell, 0.0
                else:
                    lx, ly = math.sin(turn) / k, (1.0 - math.cos(turn)) / k
                motions.append((lx, ly, int(round(turn / dth)), ell * (1.0 if d > 0 else grid.reverse_cost)))
        shifts = []
        for h in range(H):
            c, s = math.cos(h * dth), math.sin(h * dth)
            for lx, ly, dk, cost in motions:
                di, dj = int(round((c * lx - s * ly) / TABLE_CELL)), int(round((s * lx + c * ly) / TABLE_CELL))
                shifts.append((h, (h + dk) % H, di, dj, np.float32(cost)))
        for _ in range(4 * n):
            changed = False
            for h, h2, di, dj, cost in shifts:
                # V[h][i, j] <- cost + V[h2][i + di, j + dj]
                src = V[h2, max(0, di):size + min(0, di), max(0, dj):size + min(0, dj)]
                dst = V[h, max(0, -di):size + min(0, -di), max(0, -dj):size + min(0, -dj)]
                cand = src + cost
                better = cand < dst - 1e-4
                if better.any():
                    dst[better] = cand[better]
                    changed = True
            if not changed:
                break
        self.V = V

    def __call__(self, dx: float, dy: float, dyaw: float) -> float:
        i, j = int(round(dx / self.cell)) + self.n, int(round(dy / self.cell)) + self.n
        if not (0 <= i <= 2 * self.n and 0 <= j <= 2 * self.n):
            return 0.0
        k = int(round(dyaw / (2.0 * math.pi / self.headings))) % self.headings
        v = float(self.V[k, i, j])
        return v if math.isfinite(v) else 0.0


_COST_TABLES: dict[tuple, CostTable] = {}


def cost_table(kappa: float, grid: SearchGrid, directions: tuple[int, ...]) -> CostTable:
    """The cached :class:`CostTable`."""
    key = (round(kappa, 9), grid.primitive_length, grid.headings, grid.reverse_cost, tuple(sorted(directions)))
    table = _COST_TABLES.get(key)
    if table is None:
        if len(_COST_TABLES) > 16:
            _COST_TABLES.clear()
        table = _COST_TABLES[key] = CostTable(kappa, grid, tuple(sorted(directions)))
    return table


class _Heuristic:
    """Lower bound of the tractor travel left: the trailer axle's distance around the obstacles and
    the heading change over its tightest curvature."""

    def __init__(self, goal: np.ndarray, obstacles: np.ndarray, box, half_width: float, kappa: float,
                 table: CostTable | None = None):
        self.goal = goal
        self.kappa = kappa
        self.table = table
        self.cg, self.sg = math.cos(goal[2]), math.sin(goal[2])
        self.grid = None
        if len(obstacles):
            (x0, x1), (y0, y1) = box
            cell = max(0.5, math.sqrt((x1 - x0) * (y1 - y0) / HEURISTIC_CELLS))
            nx, ny = int(math.ceil((x1 - x0) / cell)) + 1, int(math.ceil((y1 - y0) / cell)) + 1
            xs, ys = x0 + cell * np.arange(nx), y0 + cell * np.arange(ny)
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            clear = np.full(gx.shape, np.inf)
            for ox, oy, r in obstacles:
                clear = np.minimum(clear, np.hypot(gx - ox, gy - oy) - r)
            free = clear >= half_width - 0.75 * cell
            gi = (int(np.clip(round((goal[0] - x0) / cell), 0, nx - 1)), int(np.clip(round((goal[1] - y0) / cell), 0, ny - 1)))
            free[gi] = True
            self.grid = _wavefront(free, gi, cell)
            self.origin, self.cell, self.shape = (x0, y0), cell, (nx, ny)

    def __call__(self, x: float, y: float, yaw: float) -> float:
        turn = abs(math.remainder(yaw - self.goal[2], 2.0 * math.pi)) / self.kappa
        if self.table is not None:      # the pose in the goal's frame
            ex, ey = x - self.goal[0], y - self.goal[1]
            turn = max(turn, self.table(self.cg * ex + self.sg * ey, -self.sg * ex + self.cg * ey, yaw - self.goal[2]))
        if self.grid is None:
            return max(math.hypot(x - self.goal[0], y - self.goal[1]), turn)
        i = min(max(int(round((x - self.origin[0]) / self.cell)), 0), self.shape[0] - 1)
        j = min(max(int(round((y - self.origin[1]) / self.cell)), 0), self.shape[1] - 1)
        d = self.grid[i, j]
        return max(d - self.cell, math.hypot(x - self.goal[0], y - self.goal[1]), turn)


def goal_blocked(vehicle: VehicleParams, settings, table: PrimitiveTable, goal: np.ndarray,
                 obstacles: np.ndarray) -> str | None:
    """Why no state at the goal pose is clear (at every combination of hitch bins a covering circle
    comes within the margin of an obstacle), or None. The reason names the obstacle that blocks the
    hitches that come nearest to clear."""
    if not len(obstacles):
        return None
    margin = settings.safety_margin + SEARCH_MARGIN
    codes = range(int(np.prod(table.sizes)))
    hitches = np.array([table.bins(c) for c in codes], float) * table.grid.hitch_step      # (H, N)
    states = np.vstack([np.tile(goal[:3, None], (1, len(hitches))), hitches.T])          # (3 + N, H)
    rows = obstacle_clearances(states, vehicle, table.circles, obstacles.T, margin)
    slack = np.array(rows, float).reshape(len(table.circles), len(obstacles), len(hitches)).min(axis=0)
    best = int(np.argmax(slack.min(axis=0)))          # the hitches nearest to clear
    if slack[:, best].min() >= 0:
        return None
    ob = obstacles[int(np.argmin(slack[:, best]))]
    return (f"at the goal pose the vehicle's covering circles come within the safety margin "
            f"({settings.safety_margin:.2f} m + {SEARCH_MARGIN:.2f} m) of the obstacle at ({ob[0]:.2f}, {ob[1]:.2f}) "
            f"radius {ob[2]:.2f} m at every hitch angle")


def search(vehicle: VehicleParams, settings, start: np.ndarray, goal: np.ndarray, directions: tuple[int, ...],
           obstacles: np.ndarray, grid: SearchGrid | None = None) -> SearchResult:
    """The cheapest route found from ``start`` (3 + N,) to ``goal`` (x, y, yaw) driving in
    ``directions`` ((1,), (-1,) or both: any number of cusps), clear of ``obstacles`` (K, 3) with the
    trailer axle inside the position box. Raises :class:`NoRouteError` with the reason when the
    goal is not reachable at this resolution or the budget ran out."""
    t0 = time.perf_counter()
    grid = grid or SearchGrid.from_settings(settings)
    table = primitive_table(vehicle, settings, grid)
    start = np.asarray(start, float)
    goal = np.asarray(goal, float)[:3]
    obstacles = np.asarray(obstacles, float).reshape(-1, 3)
    (bx0, bx1), (by0, by1) = settings.x_range, settings.y_range
    blocked = goal_blocked(vehicle, settings, table, goal, obstacles)
    names = " or ".join("forward" if d > 0 else "backward" for d in directions) + (
        ", any number of changes of direction" if len(directions) > 1 else "")
    if blocked:
        raise NoRouteError(f"no manoeuvre to the goal ({goal[0]:.2f}, {goal[1]:.2f}, yaw {goal[2]:.2f}): {blocked}")
    margin = settings.safety_margin + SEARCH_MARGIN
    reach = vehicle.chain_length + vehicle.tractor_length + grid.primitive_length + 1.0
    steady = chain_curvature(table.bounds, vehicle)
    # the last axle's tightest curvature: tan(hitch) / L at its bound (on-axle), the steady turn's at least
    kappa = max(steady, math.tan(table.bounds[-1]) / vehicle.trailers[-1].length)
    heuristic = _Heuristic(goal, obstacles, (settings.x_range, settings.y_range), 0.5 * vehicle.width, kappa,
                           cost_table(TABLE_CURVATURE_FACTOR * steady, grid, tuple(directions)))
    res, yaw_step = grid.resolution, 2.0 * math.pi / grid.headings
    goal_pos, goal_yaw = GOAL_POSITION_CELLS * res, GOAL_HEADING_BINS * yaw_step
    allowed = set(directions)

    # the start's own clearance: a start inside the margin may leave it, never go deeper at first
    start_prims = table.build(start[3:])
    relax = margin
    if len(obstacles):
        d0 = float(np.min(np.array(obstacle_clearances(start, vehicle, table.circles, obstacles.T, 0.0), float)))
        relax = min(margin, d0 - 1e-6)

    # node arrays
    xs, ys, yaws, codes, gs, parents, prims, pidx, dirs, rates, depth = ([] for _ in range(11))

    def add(x, y, yaw, code, g, parent, prim, k, d, rate, dep):
        xs.append(x); ys.append(y); yaws.append(yaw); codes.append(code); gs.append(g)
        parents.append(parent); prims.append(prim); pidx.append(k); dirs.append(d); rates.append(rate)
        depth.append(dep)
        return len(xs) - 1

    def key(x, y, yaw, code):
        return (int(math.floor((x - bx0) / res)), int(math.floor((y - by0) / res)),
                int(round(yaw / yaw_step)) % grid.headings, hitch_key[code])

    hitch_key = [tuple((k + km) // HITCH_KEY_BINS for k, km in zip(table.bins(c), table.kmax))
                 for c in range(int(np.prod(table.sizes)))]

    root = add(float(start[0]), float(start[1]), float(start[2]), -1, 0.0, -1, None, -1, 0, 0, 0)
    openq = [(HEURISTIC_WEIGHT * heuristic(*start[:3]), 0, root)]
    best: dict[tuple, float] = {}
    closed: set[tuple] = set()
    expansions, counter, found = 0, 1, None
    out_of_time = False
    while openq:
        _, _, n = heapq.heappop(openq)
        x, y, yaw, code = xs[n], ys[n], yaws[n], codes[n]
        k = key(x, y, yaw, code) if n != root else None
        if k is not None:
            if k in closed:
                continue
            closed.add(k)
        if n != root and math.hypot(x - goal[0], y - goal[1]) <= goal_pos and \
                abs(math.remainder(yaw - goal[2], 2.0 * math.pi)) <= goal_yaw:
            found = n
            break
        expansions += 1
        if expansions % CHECK_EVERY == 0 and time.perf_counter() - t0 > grid.time_budget:
            out_of_time = True
            break
        P = start_prims if n == root else table.of_code(code)
        if not len(P.direction):
            continue
        c, s = math.cos(yaw), math.sin(yaw)
        need = relax if depth[n] < 2 else margin
        ok = np.isin(P.direction, list(allowed))
        # the trailer axle inside the box at every sample
        sx = x + c * P.samples[:, 1:, 0] - s * P.samples[:, 1:, 1]
        sy = y + s * P.samples[:, 1:, 0] + c * P.samples[:, 1:, 1]
        ok &= np.all((sx >= bx0) & (sx <= bx1) & (sy >= by0) & (sy <= by1), axis=1)
        lack = np.zeros(len(ok))                        # cost of the margin each primitive lacks
        if len(obstacles) and ok.any():
            near = obstacles[np.hypot(obstacles[:, 0] - x, obstacles[:, 1] - y) - obstacles[:, 2] < reach]
            if len(near):
                cx = x + c * P.circles[..., 0] - s * P.circles[..., 1]
                cy = y + s * P.circles[..., 0] + c * P.circles[..., 1]
                d = np.hypot(cx[..., None] - near[:, 0], cy[..., None] - near[:, 1]) - near[:, 2]
                radii = np.tile(table.radii, P.circles.shape[1] // len(table.radii))
                clear = np.min(d.min(axis=2) - radii, axis=1)
                ok &= clear >= min(0.0, need)
                lack = np.maximum(0.0, need - clear) * MARGIN_COST
        for j in np.flatnonzero(ok):
            d = int(P.direction[j])
            ex, ey, eyaw = P.end[j]
            nx_, ny_ = x + c * ex - s * ey, y + s * ex + c * ey
            nyaw = yaw + eyaw
            g = gs[n] + float(P.cost[j]) + float(lack[j])
            if n != root and d != dirs[n]:
                g += grid.cusp_cost
            g += SMOOTH_COST * abs(int(P.rate[j]) - rates[n])
            ncode = int(P.end_code[j])
            kk = key(nx_, ny_, nyaw, ncode)
            if kk in closed or g >= best.get(kk, math.inf) - 1e-9:
                continue
            h = heuristic(nx_, ny_, nyaw)
            if not math.isfinite(h):
                continue
            best[kk] = g
            m = add(nx_, ny_, nyaw, ncode, g, n, P, int(j), d, int(P.rate[j]), depth[n] + 1)
            heapq.heappush(openq, (g + HEURISTIC_WEIGHT * h, counter, m))
            counter += 1
    elapsed = time.perf_counter() - t0
    where = (f"to the goal ({goal[0]:.2f}, {goal[1]:.2f}, yaw {goal[2]:.2f}) {names} inside the position box "
             f"x {tuple(settings.x_range)}, y {tuple(settings.y_range)} with every hitch within "
             f"{', '.join(f'{b:.2f}' for b in table.bounds)} rad")
    if found is None:
        if out_of_time:
            raise NoRouteError(f"no manoeuvre found {where} within the search budget of {grid.time_budget:g} s "
                               f"({expansions} states explored; planner.search_time)")
        raise NoRouteError(f"no manoeuvre exists {where}: every state reachable at the search's resolution "
                           f"({res:g} m, {grid.headings} headings, {grid.hitch_step:g} rad of hitch) was explored "
                           f"({expansions} states) without reaching the goal pose")
    return SearchResult(_segments(found, parents, prims, pidx, xs, ys, yaws, start), expansions, elapsed, gs[found])


def _segments(found, parents, prims, pidx, xs, ys, yaws, start) -> list[SearchSegment]:
    chain = []
    n = found
    while parents[n] >= 0:
        chain.append(n)
        n = parents[n]
    chain.reverse()
    segments: list[SearchSegment] = []
    cur_dir, states, steers, travel = None, [], [], 0.0
    for n in chain:
        p, j = prims[n], pidx[n]
        par = parents[n]
        x, y, yaw = xs[par], ys[par], yaws[par]
        c, s = math.cos(yaw), math.sin(yaw)
        smp = p.samples[j].copy()
        wx = x + c * smp[:, 0] - s * smp[:, 1]
        wy = y + s * smp[:, 0] + c * smp[:, 1]
        smp[:, 0], smp[:, 1], smp[:, 2] = wx, wy, yaw + smp[:, 2]
        d = int(p.direction[j])
        if d != cur_dir:
            if cur_dir is not None:
                segments.append(SearchSegment(cur_dir, np.vstack(states), np.concatenate(steers), travel))
            cur_dir, states, steers, travel = d, [smp], [p.steer[j]], 0.0
        else:
            states.append(smp[1:])
            steers.append(p.steer[j])
        travel += p.length
    segments.append(SearchSegment(cur_dir, np.vstack(states), np.concatenate(steers), travel))
    segments[0].states[0] = start
    return segments

