"""The paper's approach planner (MobiKa §IV): rate the cells around a person, pick the best, face the person."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from mobika_server.config_base import Section
from mobika_server.geometry import wrap_angle, wrap_angles
from mobika_server.grid_transforms import dilate_rows
from mobika_server.mapping.costmap_grid import INSCRIBED, LETHAL, Costmap
from mobika_server.messages import Pose2D
from mobika_server.planning.sight import line_of_sight
from mobika_server.planning.wavefront import Wavefront, path_lengths, step_lengths

POSTURES = ("standing", "sitting", "lying")
NO_FREE_CELL = "no free cell in the search area"
NO_REACHABLE_CELL = "no reachable cell"
NO_VISIBLE_CELL = "no reachable cell with a view of the person"
ROBOT_OUTSIDE = "robot outside the costmap"
TIE = 1e-9  # totals closer than this are equal; the first cell in row-major order wins
EPS = 1e-9  # [m, rad] slack on the search area's bounds

WavefrontFn = Callable[[np.ndarray, tuple[int, int], np.ndarray, np.ndarray, float, float], Wavefront]


class ApproachConfig(Section):
    """[approach]: the paper's search area, cost weights and wavefront limit, and the goal hysteresis.

    Angle convention: a cell's angle α [rad] is its bearing seen from the person's centre, measured CCW from the
    person's facing direction θ and wrapped to (−π, π]: 0 = straight in front, ±90° = exactly beside, 180° =
    behind. A standing person has one sector of width α1 centred on 0 (the paper's unidirectional α_mean = 0°); a
    sitting person has two of width α2 centred on ±side_mean. The default side_mean = 60° is the paper's table
    value (α_mean = 60°, α1 = α2 = 90°), so each side sector spans 15°–105°. The paper's final bidirectional
    orientations of 79°–103° (the same bearing, read relative to the person) lie in the rear part of those
    sectors: the table in front of the seated persons fills the front part of each sector with occupied or
    inflated cells, and the reported maximum of 103° sits just inside the 105° rear edge. side_mean_deg = 90
    centres the sectors exactly beside the person.

    A lying (fallen) person is reported by the head position (x, y) and θ = the direction the head points (from
    the feet to the head, as the simulator's lying body); the search area is centred on the upper body,
    lying_offset behind the head along −θ, with two sectors of width lying_alpha centred on ±lying_mean from θ.
    """

    r_min: float = Field(0.45, gt=0, le=5.0, description="[m] nearest cell centre to the person (paper 0.45)")
    r_max: float = Field(0.9, gt=0, le=5.0, description="[m] farthest cell centre from the person (paper 0.9)")
    alpha_front_deg: float = Field(
        90.0, gt=0, le=360, description="[deg] α1: width of the one sector in front of a standing person (paper 90)"
    )
    alpha_side_deg: float = Field(
        90.0, gt=0, le=180, description="[deg] α2: width of each of a sitting person's two side sectors (paper 90)"
    )
    side_mean_deg: float = Field(
        60.0, ge=0, le=180, description="[deg] α_mean of the side sectors from the facing direction: 0 front, 90 "
        "exactly beside, 180 behind (paper 60 at the table)"
    )
    lying_offset: float = Field(
        0.35, ge=-1.5, le=1.5, description="[m] from the reported head position back along the body (−θ) to the "
        "upper-body centre the lying search area is centred on (−0.5 if (x, y) is the body centre)"
    )
    lying_alpha_deg: float = Field(60.0, gt=0, le=180, description="[deg] width of each sector beside a lying person")
    lying_mean_deg: float = Field(
        90.0, ge=0, le=180, description="[deg] mean of the lying sectors from the head direction θ: 90 beside the "
        "upper body, smaller towards the head"
    )
    m_cm: float = Field(0.005, ge=0, le=100, description="[1/cost] weight of the costmap value C (0…252)")
    m_path: float = Field(1.0, ge=0, le=100, description="[1/m] weight of the path length l")
    m_dist: float = Field(
        2.0, ge=0, le=100, description="[1/m] weight of the radius r (above m_path, so the path, which changes by at "
        "most 1 m per m of radius, does not decide the distance)"
    )
    m_angle: float = Field(1.0, ge=0, le=100, description="[1/rad] weight of the angle error |α_mean − α|")
    path_metric: Literal["octile", "steps"] = Field(
        "octile", description="path length l of the wavefront: 'octile' (a diagonal step is √2 cells, close to the "
        "length driven) or 'steps' (every step is one cell, as the paper's Lee/BFS counts)"
    )
    max_path_ratio: float = Field(
        2.0, ge=1.0, le=20, description="the wavefront stops at this times the straight-line distance from the robot "
        "to the farthest candidate (plus path_margin); longer paths count as unreachable"
    )
    path_margin: float = Field(1.0, ge=0, le=100, description="[m] added to the wavefront's depth limit")
    preferred_distance: float | None = Field(
        None, gt=0, le=5.0, description="[m] r_pref for persons without their own: c_dist = |r − r_pref| · m_dist; "
        "unset: c_dist = r · m_dist as in the paper"
    )
    lethal_cost: int = Field(
        INSCRIBED, ge=1, le=255, description="costmap value from which cells are dropped and block the wavefront"
    )
    start_escape: float = Field(
        0.35, ge=0.0, le=2.0, description="[m] a robot on an inscribed cell (beside a bed, close to a person) starts "
        "the wavefront through the inscribed, not lethal, cells this close to it; 0: only from its own cell"
    )
    wavefront_slack: float = Field(
        1.0, ge=0, le=100, description="[m] the wavefront first searches the region holding every path up to the "
        "free-space length to each candidate plus this (it grows only where a longer detour could matter)"
    )
    visibility: bool = Field(
        True, description="keep only candidates from which the person's upper body can be seen (issue 16)"
    )
    view_ignore_radius: float = Field(
        0.5, ge=0, le=2.0, description="[m] obstacles closer than this to the person's (upper-body) centre do not "
        "block the view: the sofa, chair or bed they use, their own legs or body, a walker"
    )
    view_feet_offset: float = Field(
        0.5, ge=0, le=1.5, description="[m] a seated person's feet this far ahead of their centre (along θ): the "
        "lower legs the lidar sees there are the person's own and do not block the view"
    )
    view_feet_radius: float = Field(0.15, ge=0, le=1.0, description="[m] radius of that feet zone")
    view_seat_radius: float = Field(
        0.2, ge=0, le=1.0, description="[m] the static map's obstacle patch reaching this close to the person's "
        "centre is their seat or bed (ignored near them like their own lidar marks); every other static obstacle "
        "(walls) blocks the view however close to them"
    )
    view_min_area: float = Field(
        0.02, ge=0, le=5.0, description="[m²] occupied patches (8-connected) smaller than this do not block the "
        "view: table and chair legs; walls, cupboards and other solid furniture do"
    )
    detector_near: float | None = Field(
        None, ge=0, le=3.0, description="[m] the person detector, when it is the robot's own camera, sees nobody "
        "nearer than this to the robot's centre (the camera's mount ahead of the centre plus its range_min): goal "
        "cells keep the person's reported position at least this plus detector_margin away, so the robot at its goal "
        "still sees them (not for a lying person: part of the 1.7 m body stays beyond it); unset: 0, but for the "
        "simulated camera model (its robot_camera's x + range_min)"
    )
    detector_margin: float = Field(
        0.1, ge=0, le=1.0, description="[m] added to detector_near: the detector's position noise and the goal "
        "tolerance"
    )
    goal_clearance: float = Field(
        0.0, ge=0, le=0.5, description="[m] a goal cell's centre lies at least the robot's radius plus this from "
        "the edge of every static map obstacle cell (the costmap's inflation measures to cell centres, so a cell "
        "it calls free can be 0.226 m from a pillar's edge: a 0.25 m robot standing there touches it); 0.03 or "
        "more moved the lab's sofa approaches to r_max, beyond it with the detector's noise"
    )
    fallback_r_max: float = Field(
        1.3, ge=0, le=5.0, description="[m] when no cell of the search area is reachable and sees the person (a "
        "resident on a sofa between two others, a fall beside the bed), search again all round them from r_min to "
        "this, still preferring cells near the sectors; 0: fail instead"
    )
    fallback_max_bearing_deg: float = Field(
        135.0, ge=90, le=180, description="[deg] the fallback keeps |α| within this for a standing or sitting person "
        "(never from behind them); a lying person is searched all round the upper body"
    )
    switch_abs: float = Field(
        0.05, ge=0, le=100, description="hysteresis: a new best replaces the held goal only if its total is lower by "
        "more than max(switch_abs, switch_rel · held total)"
    )
    switch_rel: float = Field(0.05, ge=0, le=1.0, description="relative part of the hysteresis margin")
    switch_after: float = Field(
        1.0, ge=0, le=10, description="[s] a cheaper cell replaces a usable held goal only once cells cheaper by the "
        "margin have been found this long without a break (the costmap round a cell and the detector's noise move "
        "totals for one recompute; each switch replans the drive, perhaps the other way round an obstacle); 0: at once"
    )
    lock_distance: float = Field(
        0.4, ge=0, le=5.0, description="[m] with the robot this near the held goal, the goal is locked: no cheaper "
        "cell replaces it (c_path favours the cells around the robot, so the best cell would wander with it) until "
        "the held cell stays unusable for hold_invalid or the person moves"
    )
    hold_invalid: float = Field(
        1.0, ge=0, le=10, description="[s] with the robot within lock_distance of it, a held goal whose cell becomes "
        "occupied, unreached or hidden is kept this long (a flicker of the lidar's marks around seated persons and "
        "furniture) before another cell replaces it; farther away the best cell of the moment takes over at once"
    )
    reset_move: float = Field(0.25, ge=0, le=10, description="[m] the person moved this far: the held goal is dropped")
    reset_turn_deg: float = Field(
        30.0, ge=0, le=180, description="[deg] the person turned this far: the held goal is dropped"
    )

    @model_validator(mode="after")
    def _radii(self) -> ApproachConfig:
        if self.r_min >= self.r_max:
            raise ValueError(f"r_min ({self.r_min} m) must be below r_max ({self.r_max} m)")
        near = (self.detector_near or 0.0) + self.detector_margin
        if self.detector_near and near >= self.r_max:
            raise ValueError(f"detector_near + detector_margin ({near:.2f} m) must be below r_max ({self.r_max} m)")
        if 0 < self.fallback_r_max < self.r_max:
            raise ValueError(f"fallback_r_max ({self.fallback_r_max} m) must not be below r_max ({self.r_max} m)")
        return self


@dataclass(frozen=True, slots=True)
class Sectors:
    """A posture's search area: centre (x, y) [m], reference direction, sector means, half width and |α| limit [rad]."""

    center: tuple[float, float]
    reference: float
    means: tuple[float, ...]
    half_width: float
    max_bearing: float = math.pi  # [rad] cells with |α| beyond this are outside too


@dataclass(frozen=True, slots=True)
class ApproachPlan:
    """One recompute: the goal (None with a reason) and every free search-area cell with its costs.

    Arrays are per candidate (free cell of the search area, row-major order): rows, cols; x, y [m]; r [m] from
    the centre; alpha [rad] from the reference direction; the four costs and their total (inf where unreached);
    path_length l [m] (inf where unreached); reached; visible (the line of sight to the person is clear, or the
    check is off). ``center`` (x, y) [m] is where the goal looks; ``best``
    indexes the chosen cell. ``relaxed``: the search area of Algorithm 1 had no goal and this is the fallback
    search all round the person (cfg.fallback_r_max). Diagnostics: ``area`` cells in the search area (Algorithm 1),
    ``path_limit`` [m] the wavefront's depth limit, ``searched`` the cells of the wavefront's regions and
    ``passes`` their number.
    """

    goal: Pose2D | None
    reason: str | None
    person: Pose2D
    posture: str
    center: tuple[float, float]
    rows: np.ndarray
    cols: np.ndarray
    x: np.ndarray
    y: np.ndarray
    r: np.ndarray
    alpha: np.ndarray
    c_cm: np.ndarray
    c_path: np.ndarray
    c_dist: np.ndarray
    c_angle: np.ndarray
    total: np.ndarray
    path_length: np.ndarray
    reached: np.ndarray
    visible: np.ndarray
    best: int | None
    area: int
    path_limit: float
    searched: int
    passes: int
    relaxed: bool = False

    @property
    def candidates(self) -> int:
        """Free cells of the search area (after dropping occupied cells)."""
        return int(self.x.size)

    @property
    def reachable(self) -> int:
        """Candidates the wavefront reached within its limit."""
        return int(np.count_nonzero(self.reached))


def sectors(person: Pose2D, posture: str, cfg: ApproachConfig) -> Sectors:
    """The search-area geometry of a person in ``posture`` (see the module docstring)."""
    if posture == "standing":
        return Sectors((person.x, person.y), person.theta, (0.0,), math.radians(cfg.alpha_front_deg) / 2.0)
    if posture == "sitting":
        m = math.radians(cfg.side_mean_deg)
        return Sectors((person.x, person.y), person.theta, (m, -m), math.radians(cfg.alpha_side_deg) / 2.0)
    if posture == "lying":
        cx = person.x - cfg.lying_offset * math.cos(person.theta)
        cy = person.y - cfg.lying_offset * math.sin(person.theta)
        m = math.radians(cfg.lying_mean_deg)
        return Sectors((cx, cy), person.theta, (m, -m), math.radians(cfg.lying_alpha_deg) / 2.0)
    raise ValueError(f"unknown posture {posture!r}; expected one of {', '.join(POSTURES)}")


def plan_approach(
    costmap: Costmap,
    robot: Pose2D,
    person: Pose2D,
    posture: str,
    cfg: ApproachConfig | None = None,
    preferred_distance: float | None = None,
    *,
    view: np.ndarray | None = None,
    walls: np.ndarray | None = None,
    body_posture: str | None = None,
    wavefront: WavefrontFn | None = None,
    relax: bool = True,
    clearance: float = 0.0,
) -> ApproachPlan:
    """Recompute the approach goal for ``person`` (map frame, §IV) in ``posture``, approached by ``robot``.

    Algorithm 1 collects the search area S: the cells whose centre lies r ∈ [r_min, r_max] from the person's
    centre and inside the posture's sector(s) (see :class:`ApproachConfig`). Each cell i gets four costs, the
    cell with the least sum (c_best) becomes the goal, looking at the person's centre:

    - c_cm = C(x_i, y_i) · m_cm; cells with C >= lethal_cost (which includes unknown 255) are dropped;
    - c_path = l_i · m_path, l_i [m] from one Lee wavefront from the robot's cell serving every cell at once
      (8-connected, √2 diagonals or 1 with path_metric "steps", through cells below lethal_cost), cut where it
      becomes disproportionate:
      l > max_path_ratio · straight-line distance to the farthest candidate + path_margin; unreached cells drop;
    - c_dist = r_i · m_dist, or |r_i − r_pref| · m_dist with a preferred distance;
    - c_angle = |α_mean − α_i| · m_angle, α_mean of the nearest sector.

    Totals within 1e-9 of each other tie; the first cell in row-major order wins, so any implementation picks
    the same cell. Path lengths run between cell centres (the robot's offset inside its cell is ignored). A robot on
    an inscribed cell starts through the non-lethal cells within start_escape of it (:meth:`Costmap.escape_zone`).

    Visibility (cfg.visibility): a cell is kept only if the straight line from it to the search centre (the
    person's upper body) crosses no cell of ``view`` (bool [row, col] like the costmap: what blocks the view, by
    default the costmap's lethal cells) beyond view_ignore_radius from the centre and, for a seated person, outside
    the zone of their feet, ignoring occupied patches smaller than view_min_area (see :func:`line_of_sight`);
    ``walls`` (the static map's obstacles) block at any distance but for the person's own seat or bed.
    Hidden cells stay in the plan (visible False) with an infinite total.

    Fallback (cfg.fallback_r_max): if no cell of the search area is reachable and sees the person, the search runs
    again over every bearing from r_min to fallback_r_max, with the same costs (c_angle still to the nearest sector
    mean, so cells near the sectors win; never behind a standing or sitting person, |α| ≤ fallback_max_bearing), and
    that plan is returned with ``relaxed`` True if it has a goal. ``relax`` False skips the fallback (the approach
    task uses it only once the search area has failed for a moment).

    Cells nearer than cfg.detector_near + detector_margin to a standing or sitting person's reported position (the
    robot's camera would not see them from there) and cells whose centre lies within ``clearance`` [m] (the robot's
    radius plus cfg.goal_clearance) of a ``walls`` cell's edge (else a lethal cell's) are dropped like occupied ones.

    ``body_posture`` is the person's own posture when the search area is another's (a mode), else ``posture``.
    ``preferred_distance`` [m] is the person's own r_pref (else cfg.preferred_distance). ``wavefront`` is the
    path-length solver (a seam for peers in benchmarks and tests), by default :func:`path_lengths` (octile) or
    :func:`step_lengths` (steps) as cfg.path_metric says.
    """
    cfg = cfg or ApproachConfig()
    if wavefront is None:
        wavefront = step_lengths if cfg.path_metric == "steps" else path_lengths
    if not all(math.isfinite(v) for v in (*robot.as_tuple(), *person.as_tuple())):
        raise ValueError(f"robot {robot} and person {person} need finite coordinates")
    if preferred_distance is None:
        preferred_distance = cfg.preferred_distance
    elif not (math.isfinite(preferred_distance) and preferred_distance > 0):
        raise ValueError(f"preferred_distance must be a positive number of metres, got {preferred_distance}")
    geo = sectors(person, posture, cfg)
    feet = None
    if (body_posture or posture) == "sitting":
        feet = (person.x + cfg.view_feet_offset * math.cos(person.theta),
                person.y + cfg.view_feet_offset * math.sin(person.theta))
    views = (view, walls)
    drop = _unusable(costmap, person, body_posture or posture, cfg, walls, clearance)
    plan = _plan(costmap, robot, person, posture, cfg, preferred_distance, views, feet, wavefront, geo, cfg.r_max, drop)
    if relax and plan.goal is None and plan.reason != ROBOT_OUTSIDE and cfg.fallback_r_max > 0:
        behind = math.pi if posture == "lying" else math.radians(cfg.fallback_max_bearing_deg)
        around = Sectors(geo.center, geo.reference, geo.means, math.pi, behind)
        relaxed = _plan(
            costmap, robot, person, posture, cfg, preferred_distance, views, feet, wavefront, around,
            cfg.fallback_r_max, drop,
        )
        if relaxed.goal is not None:
            return replace(relaxed, relaxed=True)
    return plan


def _plan(
    costmap: Costmap,
    robot: Pose2D,
    person: Pose2D,
    posture: str,
    cfg: ApproachConfig,
    preferred_distance: float | None,
    views: tuple[np.ndarray | None, np.ndarray | None],
    feet: tuple[float, float] | None,
    wavefront: WavefrontFn,
    geo: Sectors,
    r_max: float,
    drop: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> ApproachPlan:
    """One pass of :func:`plan_approach` over the search area ``geo`` with rings r_min..``r_max`` [m]; ``drop``
    (rows, cols) marks further cells to leave out (:func:`_unusable`)."""
    res = costmap.resolution
    rows, cols, r, alpha, error, area = _search_area(costmap, geo, cfg, r_max)
    cost = costmap.data[rows, cols]
    keep = cost < cfg.lethal_cost
    if drop is not None and rows.size:
        keep &= ~drop(rows, cols)
    rows, cols, r, alpha, error, cost = rows[keep], cols[keep], r[keep], alpha[keep], error[keep], cost[keep]
    x, y = costmap.cell_to_world(rows, cols)
    c_cm = cost.astype(float) * cfg.m_cm
    c_dist = (r if preferred_distance is None else np.abs(r - preferred_distance)) * cfg.m_dist
    c_angle = error * cfg.m_angle
    length = np.full(rows.size, np.inf)
    limit, searched, passes, reason = 0.0, 0, 0, None
    rr, rc = (int(v) for v in costmap.world_to_cell(robot.x, robot.y))
    if not rows.size:
        reason = NO_FREE_CELL
    elif not costmap.in_bounds(np.int64(rr), np.int64(rc)):
        reason = ROBOT_OUTSIDE
    else:
        far = float(np.hypot(rows - rr, cols - rc).max()) * res
        limit = cfg.max_path_ratio * far + cfg.path_margin
        free = costmap.data < cfg.lethal_cost
        if not free[rr, rc] and costmap.data[rr, rc] < LETHAL and cfg.start_escape > 0:
            zr, zc, zone = costmap.escape_zone(rr, rc, cfg.start_escape)
            free[zr, zc] |= zone
        wf = wavefront(free, (rr, rc), rows, cols, limit / res, cfg.wavefront_slack / res)
        length, searched, passes = wf.lengths * res, wf.cells, wf.passes
    reached = np.isfinite(length) & (length <= limit + EPS)
    visible = np.ones(rows.size, dtype=bool)
    if cfg.visibility and rows.size:
        view, walls = views
        blockers = view if view is not None else costmap.data >= LETHAL
        visible = line_of_sight(blockers, res, costmap.origin, rows, cols, geo.center, cfg, feet, r_max, walls)
    c_path = np.where(reached, length * cfg.m_path, np.inf)
    total = np.where(reached & visible, c_cm + c_path + c_dist + c_angle, np.inf)
    best, goal = None, None
    if np.isfinite(total).any():
        best = int(np.flatnonzero(total <= total.min() + TIE)[0])
        goal = facing(float(x[best]), float(y[best]), geo.center)
    elif reason is None:
        reason = NO_VISIBLE_CELL if reached.any() else NO_REACHABLE_CELL
    return ApproachPlan(
        goal, reason, person, posture, geo.center, rows, cols, x, y, r, alpha, c_cm, c_path, c_dist, c_angle, total,
        np.where(reached, length, np.inf), reached, visible, best, area, limit, searched, passes,
    )


def _unusable(
    costmap: Costmap, person: Pose2D, posture: str, cfg: ApproachConfig, walls: np.ndarray | None, clearance: float
) -> Callable[[np.ndarray, np.ndarray], np.ndarray] | None:
    """The cells (rows, cols) -> bool a goal may not take: in the robot camera's near blind zone of a standing or
    sitting person, or
    within ``clearance`` [m] of an obstacle cell's edge (``walls``, else the lethal cells); None if neither applies."""
    near = (cfg.detector_near + cfg.detector_margin) if cfg.detector_near and posture != "lying" else 0.0
    if near <= 0.0 and clearance <= 0.0:
        return None
    blocked = walls if walls is not None else costmap.data == LETHAL

    def drop(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        x, y = costmap.cell_to_world(rows, cols)
        out = np.hypot(x - person.x, y - person.y) < near - EPS
        if clearance > 0.0:
            out |= near_blocked(blocked, rows, cols, clearance, costmap.resolution)
        return out

    return drop


def near_blocked(blocked: np.ndarray, rows: np.ndarray, cols: np.ndarray, clearance: float, res: float) -> np.ndarray:
    """Whether each cell (rows, cols)'s centre lies within ``clearance`` [m] of the edge of a ``blocked`` cell (grid
    cells of ``res`` [m]): the blocked cells dilated by the disc of cell offsets whose centre-to-edge distance is
    below ``clearance``, one running maximum along the columns per row of the disc, instead of one distance per cell
    and blocked cell."""
    n = math.ceil(clearance / res) + 1
    edge = np.maximum(np.abs(np.arange(-n, n + 1)) * res - 0.5 * res, 0.0)  # [m] along one axis, by cell offset
    disc = edge[:, None] ** 2 + edge[None, :] ** 2 < clearance * clearance - EPS  # each row a run round offset 0
    r0, r1 = max(int(rows.min()) - n, 0), min(int(rows.max()) + n + 1, blocked.shape[0])
    c0, c1 = max(int(cols.min()) - n, 0), min(int(cols.max()) + n + 1, blocked.shape[1])
    window = np.pad(blocked[r0:r1, c0:c1].astype(np.uint8), ((n, n), (0, 0)))
    height = r1 - r0
    near = np.zeros((height, c1 - c0), dtype=bool)
    spread: dict[int, np.ndarray] = {}
    for dr, run in enumerate(disc.sum(axis=1)):
        if run:
            if run not in spread:
                spread[run] = dilate_rows(window, int(run))
            near |= spread[run][dr:dr + height]
    return near[rows - r0, cols - c0]


def facing(x: float, y: float, center: tuple[float, float]) -> Pose2D:
    """The goal at (x, y) [m] looking at the person's centre.

    The paper writes α_r = α_h − arctan((y_cm − y_h)/(x_cm − x_h)) + π; its geometric intent, the robot looking at
    the person's centre, is the bearing atan2(y_h − y_cm, x_h − x_cm) used here.
    """
    return Pose2D(x, y, wrap_angle(math.atan2(center[1] - y, center[0] - x)))


def _search_area(
    costmap: Costmap, geo: Sectors, cfg: ApproachConfig, r_max: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Algorithm 1, vectorised over the cells around the centre: rows, cols, r [m], α and |α_mean − α| [rad]."""
    cx, cy = geo.center
    res, (ox, oy) = costmap.resolution, costmap.origin
    reach = r_max + res
    r0 = max(math.floor((cy - reach - oy) / res), 0)
    r1 = min(math.floor((cy + reach - oy) / res) + 1, costmap.height)
    c0 = max(math.floor((cx - reach - ox) / res), 0)
    c1 = min(math.floor((cx + reach - ox) / res) + 1, costmap.width)
    if r0 >= r1 or c0 >= c1:
        empty = np.zeros(0)
        return empty.astype(np.int64), empty.astype(np.int64), empty, empty, empty, 0
    x, y = costmap.cell_to_world(np.arange(r0, r1), np.arange(c0, c1))  # y per row, x per column
    dx, dy = x - cx, y - cy
    r = np.hypot(dx[None, :], dy[:, None])
    rows, cols = np.nonzero((r >= cfg.r_min - EPS) & (r <= r_max + EPS))  # the ring first: angles only there
    r, dx, dy = r[rows, cols], dx[cols], dy[rows]
    alpha = wrap_angles(np.arctan2(dy, dx) - geo.reference)
    error = np.min([np.abs(wrap_angles(alpha - m)) for m in geo.means], axis=0)
    inside = (error <= geo.half_width + EPS) & (np.abs(alpha) <= geo.max_bearing + EPS)
    return rows[inside] + r0, cols[inside] + c0, r[inside], alpha[inside], error[inside], int(np.count_nonzero(inside))


class ApproachTracker:
    """Goal hysteresis: hold the previous goal cell unless the new best is cheaper by more than the margin, the held
    cell became unusable (near it: stayed so for hold_invalid), or the person moved, turned or changed posture; near
    the held goal (lock_distance) only the last two replace it."""

    def __init__(self, cfg: ApproachConfig | None = None) -> None:
        self.cfg = cfg or ApproachConfig()
        self.goal: Pose2D | None = None
        self.reason = "no goal yet"
        self._person: Pose2D | None = None
        self._posture = ""
        self._invalid_since: float | None = None
        self._better_since: float | None = None

    def reset(self) -> None:
        """Forget the held goal."""
        self.goal, self._person, self._posture, self.reason = None, None, "", "reset"
        self._invalid_since, self._better_since = None, None

    def update(self, plan: ApproachPlan, robot: Pose2D | None = None, t: float | None = None) -> Pose2D | None:
        """The goal to drive to after ``plan`` (robot pose and time t [s] enable the lock and the hold of an
        unusable cell); ``reason`` says why it was kept or switched."""
        held = self._held(plan)
        if self.goal is not None and not self._moved(plan):
            near = robot is not None and (
                math.hypot(robot.x - self.goal.x, robot.y - self.goal.y) < self.cfg.lock_distance
            )
            if held is None and near and self._holding(t):  # farther away a flicker may hand the goal on: no harm
                self.reason = "held goal briefly unusable"
                return self.goal
            if held is not None and near:
                self._invalid_since, self._better_since, self.reason = None, None, "locked"
                return self.goal
        if plan.best is None:
            self.reset()
            self.reason = plan.reason or NO_REACHABLE_CELL
            return None
        if self.goal is None:
            why = "first goal"
        elif self._moved(plan):
            why = "person moved"
        elif held is None:
            why = "held goal invalid"
        else:
            margin = max(self.cfg.switch_abs, self.cfg.switch_rel * abs(float(plan.total[held])))
            why = "improved" if plan.total[plan.best] < plan.total[held] - margin else "kept"
            if why == "improved" and not self._better_long_enough(t):
                why = "kept (a cheaper cell, not yet for switch_after)"
            elif why == "kept":
                self._better_since = None
        if held is not None and why.startswith("kept"):
            index = held
        else:
            index, self._better_since = plan.best, None
        self.goal = facing(float(plan.x[index]), float(plan.y[index]), plan.center)
        self._person, self._posture, self.reason = plan.person, plan.posture, why
        self._invalid_since = None
        return self.goal

    def _better_long_enough(self, t: float | None) -> bool:
        """Cheaper cells found now: have they been found for switch_after without a break?"""
        if t is None or self.cfg.switch_after <= 0:
            return True
        if self._better_since is None:
            self._better_since = t
        return t - self._better_since >= self.cfg.switch_after

    def _holding(self, t: float | None) -> bool:
        """The held cell is unusable now: still within hold_invalid of when it became so?"""
        if t is None or self.cfg.hold_invalid <= 0:
            return False
        if self._invalid_since is None:
            self._invalid_since = t
        return t - self._invalid_since < self.cfg.hold_invalid

    def _held(self, plan: ApproachPlan) -> int | None:
        """Index of the held goal's cell among the plan's usable candidates (None: dropped, unreached or hidden)."""
        if self.goal is None:
            return None
        hit = np.flatnonzero((np.abs(plan.x - self.goal.x) < 1e-6) & (np.abs(plan.y - self.goal.y) < 1e-6))
        if not hit.size or not np.isfinite(plan.total[hit[0]]):
            return None
        return int(hit[0])

    def _moved(self, plan: ApproachPlan) -> bool:
        old, new = self._person, plan.person
        if old is None or plan.posture != self._posture:
            return True
        turned = abs(wrap_angle(new.theta - old.theta)) > math.radians(self.cfg.reset_turn_deg)
        return math.hypot(new.x - old.x, new.y - old.y) > self.cfg.reset_move or turned
