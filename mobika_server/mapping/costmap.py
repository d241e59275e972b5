"""The layered costmap (costmap_2d semantics): static map, lidar obstacle layer, depth layer, inflation."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from pydantic import Field

from ..config_base import Section
from ..messages import LaserScan, Pose2D
from ..perception.virtual_scan import VirtualScanConfig
from .costmap_grid import FREE_SPACE, LETHAL, NO_INFORMATION, Costmap
from .grid import OccupancyGrid
from .inflation import cell_distance, combine_inflation, cost_table, inflation_costs

OCCUPIED_THRESHOLD = 65  # occupancy values >= this are lethal in the static layer

Box = tuple[int, int, int, int]  # row0, row1, col0, col1 (half-open)


class CostmapConfig(Section):
    """Costmap layers and inflation (Nav2 parameter names where they exist)."""

    inflation_radius: float = Field(0.55, gt=0, le=5.0, description="[m] cost decays to 0 this far from obstacles")
    cost_scaling_factor: float = Field(3.0, gt=0, le=100, description="[1/m] exponential decay of inflated cost")
    obstacle_max_range: float = Field(3.0, gt=0, le=30, description="[m] sensor returns farther away do not mark")
    raytrace_max_range: float = Field(3.5, gt=0, le=30, description="[m] lidar rays clear free space this far")
    depth_max_range: float = Field(
        0.9,
        ge=0,
        le=10,
        description="[m] the depth layer marks and clears only this near base_link: the camera (0.95 m high, 45° "
        "down, 58° vfov) sees the whole band up to table height (0.72 m) only within about 0.9 m, so farther it "
        "could neither clear what it marked nor tell an unseen table top from free space",
    )
    local_size: float = Field(4.0, gt=0.5, le=50, description="[m] side of the local rolling window")
    track_unknown: bool = Field(True, description="unknown static cells stay NO_INFORMATION (else free)")
    depth_layer: bool = Field(True, description="mark obstacles from the depth camera's virtual scan")
    still_update_rate: float = Field(
        2.0, gt=0, le=50,
        description="[Hz] scans and depth frames integrated at most this often while the robot stands with no task "
        "and no teleop (pose within 1 cm and 0.01 rad of the last integration); moving or busy: every new one",
    )
    virtual_scan: VirtualScanConfig = VirtualScanConfig()


def bresenham_cells(
    x0: int, y0: int, x1: np.ndarray, y1: np.ndarray, max_cells: int
) -> tuple[np.ndarray, np.ndarray]:
    """Cells (rows, cols) of costmap_2d raytraceLine from (x0, y0) to each (x1, y1) [col, row], endpoint included,
    each ray cut after ``max_cells`` steps along its dominant axis scaled as in costmap_2d."""
    dx, dy = np.asarray(x1, dtype=np.int64) - x0, np.asarray(y1, dtype=np.int64) - y0
    adx, ady = np.abs(dx), np.abs(dy)
    xdom = adx >= ady
    da, db = np.where(xdom, adx, ady), np.where(xdom, ady, adx)
    dist = np.hypot(dx, dy)
    scale = np.minimum(1.0, max_cells / np.where(dist > 0.0, dist, 1.0))
    end = np.minimum(da, (scale * da).astype(np.int64))
    counts = end + 1
    ray = np.repeat(np.arange(counts.size), counts)  # only the kept steps, ray by ray (no padded ray x step grid)
    i = np.arange(ray.size) - (np.cumsum(counts) - counts)[ray]
    # the floor of a quotient of integers below 2**26 is exact in float64, and float division is the faster
    minor = np.floor(((da // 2)[ray] + i * db[ray]) / np.maximum(da, 1)[ray]).astype(np.int64)
    xd = xdom[ray]
    cols = x0 + np.where(xd, i, minor) * np.sign(dx)[ray]
    rows = y0 + np.where(xd, minor, i) * np.sign(dy)[ray]
    return rows, cols


class LayeredCostmap:
    """Static, obstacle (lidar), contact (bumper) and depth (virtual scan) layers combined by max into a master grid, then
    inflated. Only the window around cells whose combined cost changed is re-inflated (exactly, see ``_refresh``), on
    the next read of the master grid.

    Layers follow Nav2: the obstacle and depth layers hold NO_INFORMATION / FREE / LETHAL and are merged with
    updateWithMax (a layer's unknown cell is skipped, its known value overwrites master unknown or lower costs),
    so lidar clearing turns static-unknown space free but never removes static obstacles. Only the virtual scan
    clears the depth layer, so a table top the lidar sees under stays lethal until the camera sees it gone.
    """

    def __init__(self, grid: OccupancyGrid, inscribed_radius: float, cfg: CostmapConfig | None = None) -> None:
        if grid.origin[2] != 0.0:
            raise ValueError(f"costmaps need an unrotated map (origin yaw 0), got yaw {grid.origin[2]} rad")
        self.cfg = cfg or CostmapConfig()
        self.resolution = float(grid.resolution)
        self.origin = (float(grid.origin[0]), float(grid.origin[1]))
        self.inscribed_radius = float(inscribed_radius)
        self._default = NO_INFORMATION if self.cfg.track_unknown else FREE_SPACE
        unknown = np.uint8(self._default)
        self._static = np.where(grid.data >= OCCUPIED_THRESHOLD, np.uint8(LETHAL), np.uint8(FREE_SPACE))
        self._static[grid.data < 0] = unknown
        self._obstacle = np.full(grid.data.shape, unknown, dtype=np.uint8)
        self._depth = np.full(grid.data.shape, unknown, dtype=np.uint8)
        self._contact = np.full(grid.data.shape, unknown, dtype=np.uint8)
        self._keepout = np.full(grid.data.shape, NO_INFORMATION, dtype=np.uint8)
        self._depth_enabled = self.cfg.depth_layer
        c = self.cfg
        self._table = cost_table(self.resolution, inscribed_radius, c.inflation_radius, c.cost_scaling_factor)
        self._margin = cell_distance(self.cfg.inflation_radius, self.resolution) + 1
        self._base = self._static.copy()
        self._master = self._static.copy()
        self._stale = np.zeros(grid.data.shape, dtype=bool)  # master cells whose inflation waits for a read of them
        self._refresh(self._full(), force=True)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self._static.shape[0]), int(self._static.shape[1]))

    @property
    def depth_enabled(self) -> bool:
        return self._depth_enabled

    def update(self, pose: Pose2D, scan: LaserScan | None, virtual_scan: LaserScan | None) -> None:
        """Raytrace-clear then mark the obstacle layer with ``scan`` (marks within obstacle_max_range, clears within
        raytrace_max_range) and the depth layer with ``virtual_scan`` (both within depth_max_range), each taken at
        robot pose ``pose`` [map frame] from its mount; then re-combine and re-inflate what changed."""
        c = self.cfg
        boxes = []
        if scan is not None:
            boxes.append(self._trace(self._obstacle, pose, scan, c.obstacle_max_range, c.raytrace_max_range))
        if virtual_scan is not None and self._depth_enabled:
            depth_mark = min(c.obstacle_max_range, c.depth_max_range)
            boxes.append(self._trace(self._depth, pose, virtual_scan, depth_mark, c.depth_max_range))
        box = _union([b for b in boxes if b is not None])
        if box is not None:
            self._refresh(box)

    def mark_lethal(self, x: float, y: float, radius: float = 0.0) -> None:
        """Mark the cells within ``radius`` [m] of (x, y) [m] (at least the cell holding it) lethal in the contact
        layer, e.g. where the bumper hit. Sensors do not clear it (what the bumper found, neither sensor may see);
        only :meth:`clear_obstacles` does."""
        res, (ox, oy) = self.resolution, self.origin
        h, w = self.shape
        n = int(math.ceil(radius / res)) + 1
        c_mid, r_mid = int(math.floor((x - ox) / res)), int(math.floor((y - oy) / res))
        r0, r1, c0, c1 = max(r_mid - n, 0), min(r_mid + n + 1, h), max(c_mid - n, 0), min(c_mid + n + 1, w)
        if r0 >= r1 or c0 >= c1:
            return
        rows, cols = np.mgrid[r0:r1, c0:c1]
        cx, cy = ox + (cols + 0.5) * res, oy + (rows + 0.5) * res
        hit = np.hypot(cx - x, cy - y) <= radius
        if 0 <= r_mid < h and 0 <= c_mid < w:
            hit[r_mid - r0, c_mid - c0] = True
        self._contact[r0:r1, c0:c1][hit] = LETHAL
        self._refresh((r0, r1, c0, c1))

    def set_keepout(self, mask: np.ndarray | None) -> None:
        """Keep-out zones (Nav2 keepout filter): cells where ``mask`` (the map's shape) is True are lethal whatever
        the sensors see, until replaced; None removes them. Sensors and clear_obstacles never touch this layer."""
        if mask is not None and mask.shape != self._keepout.shape:
            raise ValueError(f"keep-out mask shape {mask.shape} differs from the costmap's {self._keepout.shape}")
        self._keepout = np.where(mask, np.uint8(LETHAL), np.uint8(NO_INFORMATION)) if mask is not None else (
            np.full(self._keepout.shape, NO_INFORMATION, dtype=np.uint8)
        )
        self._refresh(self._full())

    def clear_obstacles(self) -> None:
        """Recovery: reset the obstacle, depth and contact layers (Nav2 clear_entirely); the static map stays."""
        self._obstacle.fill(self._default)
        self._depth.fill(self._default)
        self._contact.fill(self._default)
        self._refresh(self._full())

    def enable_depth(self, enabled: bool) -> None:
        """Switch the depth layer on or off; while off it is neither updated nor merged (its marks are kept)."""
        if enabled != self._depth_enabled:
            self._depth_enabled = bool(enabled)
            self._refresh(self._full())

    def view_blockers(self) -> np.ndarray:
        """Cells that may block a line of sight (bool [row, col]): the static map's obstacles and the lidar's marks.
        Not the depth layer (low things the camera sees, such as table tops) and not the bumper marks."""
        return (self._static == LETHAL) | (self._obstacle == LETHAL)

    def view_walls(self) -> np.ndarray:
        """The static map's obstacles (bool [row, col]): they block a line of sight however close to the person
        (but for the seat or bed they are on), unlike the lidar's marks of their own body and walker."""
        return self._static == LETHAL

    def global_costmap(self) -> Costmap:
        """The whole inflated master grid (a copy)."""
        self._inflate_stale(self._full())
        return Costmap(self._master.copy(), self.resolution, self.origin)

    def global_snapshot(self) -> Callable[[], Costmap]:
        """:meth:`global_costmap` in two halves, the same grid: the copies it needs are taken now, the stale cells
        are inflated when the returned function runs (in a worker thread: a replan's 1–6 ms off the control step).
        This costmap's own stale cells stay stale until a read of them."""
        master, found = self._master.copy(), self._stale_window(self._full())
        sub = None if found is None else self._base[found[1][0] : found[1][1], found[1][2] : found[1][3]].copy()

        def finish() -> Costmap:
            if found is not None:
                window, read = found
                master[window[0] : window[1], window[2] : window[3]] = self._inflated(sub, window, read)
            return Costmap(master, self.resolution, self.origin)

        return finish

    def combined(self) -> Costmap:
        """The layers merged before inflation (a copy), e.g. to show the marks in the dashboard."""
        return Costmap(self._base.copy(), self.resolution, self.origin)

    def local_costmap(self, pose: Pose2D) -> Costmap:
        """The rolling window of side local_size [m] centred on ``pose``, aligned to the global cells; cells beyond
        the map read NO_INFORMATION (or free without track_unknown)."""
        res, (ox, oy) = self.resolution, self.origin
        n = max(1, int(round(self.cfg.local_size / res)))
        c0 = int(math.floor((pose.x - ox) / res + 1e-9)) - n // 2
        r0 = int(math.floor((pose.y - oy) / res + 1e-9)) - n // 2
        out = np.full((n, n), self._default, dtype=np.uint8)
        h, w = self.shape
        rs, re, cs, ce = max(r0, 0), min(r0 + n, h), max(c0, 0), min(c0 + n, w)
        if rs < re and cs < ce:
            self._inflate_stale((rs, re, cs, ce))
            out[rs - r0 : re - r0, cs - c0 : ce - c0] = self._master[rs:re, cs:ce]
        return Costmap(out, res, (ox + c0 * res, oy + r0 * res))

    def _full(self) -> Box:
        return (0, self.shape[0], 0, self.shape[1])

    def _trace(
        self, layer: np.ndarray, pose: Pose2D, scan: LaserScan, mark_range: float, clear_range: float
    ) -> Box | None:
        """Clear along every beam (to its return, or to range_max for no return), then mark returns within
        ``mark_range``; ray origin is the scan's mount in the map. Returns the bounding box of touched cells."""
        res, (ox, oy) = self.resolution, self.origin
        h, w = layer.shape
        m = scan.mount
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        sx, sy = pose.x + c * m.x - s * m.y, pose.y + s * m.x + c * m.y
        r = np.asarray(scan.ranges, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            hit = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
            miss = ~np.isnan(r) & (r > scan.range_max)
        rays = hit | miss
        a = scan.angles()[rays] + (pose.theta + m.yaw)
        dist = np.where(hit[rays], r[rays], scan.range_max)
        ex, ey = sx + dist * np.cos(a), sy + dist * np.sin(a)
        col0, row0 = int(math.floor((sx - ox) / res)), int(math.floor((sy - oy) / res))
        cols = np.floor((ex - ox) / res).astype(np.int64)
        rows = np.floor((ey - oy) / res).astype(np.int64)
        touched_r, touched_c = [], []
        if 0 <= row0 < h and 0 <= col0 < w and clear_range > 0.0 and len(a):
            rr, cc = bresenham_cells(col0, row0, cols, rows, cell_distance(clear_range, res))
            ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
            rr, cc = rr[ok], cc[ok]
            layer[rr, cc] = FREE_SPACE
            touched_r.append(rr)
            touched_c.append(cc)
        mark = hit[rays] & (dist <= mark_range)
        mr, mc = rows[mark], cols[mark]
        ok = (mr >= 0) & (mr < h) & (mc >= 0) & (mc < w)
        layer[mr[ok], mc[ok]] = LETHAL
        touched_r.append(mr[ok])
        touched_c.append(mc[ok])
        tr, tc = np.concatenate(touched_r), np.concatenate(touched_c)
        if not len(tr):
            return None
        return (int(tr.min()), int(tr.max()) + 1, int(tc.min()), int(tc.max()) + 1)

    def _combine(self, sl: tuple[slice, slice]) -> np.ndarray:
        """Static layer, then each active layer merged with Nav2 updateWithMax."""
        out = self._static[sl].copy()
        layers = (self._obstacle, self._contact, self._depth) if self._depth_enabled else (self._obstacle, self._contact)
        for layer in (*layers, self._keepout):
            v = layer[sl]
            take = (v != NO_INFORMATION) & ((out == NO_INFORMATION) | (out < v))
            out[take] = v[take]
        return out

    def _refresh(self, box: Box, force: bool = False) -> None:
        """Re-combine the layers in ``box``; mark the cells within R + 1 cells of any changed cell for re-inflation
        (R = inflation radius [cells]). The inflation itself waits for the next read of those cells: a standing
        robot re-marks its noisy returns ten times a second, and nothing reads the costmap until a task moves; a
        moving one reads its local window at every control step and the whole grid only at each replan."""
        r0, r1, c0, c1 = box
        new = self._combine((slice(r0, r1), slice(c0, c1)))
        changed = np.ones(new.shape, dtype=bool) if force else new != self._base[r0:r1, c0:c1]
        rows, cols = np.nonzero(changed.any(axis=1))[0], np.nonzero(changed.any(axis=0))[0]
        if not len(rows):
            return
        self._base[r0:r1, c0:c1] = new
        h, w, m = self.shape[0], self.shape[1], self._margin
        self._stale[max(r0 + rows[0] - m, 0) : min(r0 + rows[-1] + 1 + m, h),
                    max(c0 + cols[0] - m, 0) : min(c0 + cols[-1] + 1 + m, w)] = True

    def _inflate_stale(self, box: Box) -> None:
        """Re-inflate the stale cells within ``box`` (their bounding box), reading lethal cells up to R + 1 further
        out, so the result equals a whole-map inflation: a cell's cost depends only on its own combined cost and
        lethal cells at most R away. Stale cells outside ``box`` wait for a read of them."""
        found = self._stale_window(box)
        if found is None:
            return
        window, read = found
        self._stale[window[0] : window[1], window[2] : window[3]] = False
        self._master[window[0] : window[1], window[2] : window[3]] = self._inflated(
            self._base[read[0] : read[1], read[2] : read[3]], window, read)

    def _stale_window(self, box: Box) -> tuple[Box, Box] | None:
        """The bounding box of the stale cells within ``box`` and the box its inflation reads (R + 1 cells wider,
        within the grid); None if no cell there is stale."""
        r0, r1, c0, c1 = box
        stale = self._stale[r0:r1, c0:c1]
        rows, cols = np.nonzero(stale.any(axis=1))[0], np.nonzero(stale.any(axis=0))[0]
        if not len(rows):
            return None
        wr0, wr1, wc0, wc1 = r0 + rows[0], r0 + rows[-1] + 1, c0 + cols[0], c0 + cols[-1] + 1
        h, w, m = self.shape[0], self.shape[1], self._margin
        return (wr0, wr1, wc0, wc1), (max(wr0 - m, 0), min(wr1 + m, h), max(wc0 - m, 0), min(wc1 + m, w))

    def _inflated(self, sub: np.ndarray, window: Box, read: Box) -> np.ndarray:
        """The inflated costs of ``window`` from ``sub``, the combined costs of ``read``."""
        out = combine_inflation(sub, inflation_costs(sub == LETHAL, self._table))
        return out[window[0] - read[0] : window[1] - read[0], window[2] - read[2] : window[3] - read[2]]


def _union(boxes: list[Box]) -> Box | None:
    if not boxes:
        return None
    return (min(b[0] for b in boxes), max(b[1] for b in boxes), min(b[2] for b in boxes), max(b[3] for b in boxes))
