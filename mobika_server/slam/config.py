"""Options of the mapping pipeline ([mapping]): front end, keyframes, loop closure, pose graph, occupancy grid."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..config_base import Section
from ..localization.scan_matcher import ScanMatcherConfig

FRONT_END_MATCHER = ScanMatcherConfig(
    beams=180, max_range=15.0, max_dist=0.3, search_xy=0.15, search_xy_step=0.03, search_theta=0.12,
    search_theta_step=0.02, score_sigma=0.05, coarse_margin=0.0, huber_delta=0.05, iterations=15,
    inlier_distance=0.1,
)
RETRY_XY_STEP, RETRY_THETA_STEP = 0.05, 0.035  # [m], [rad] steps of the front end's wider retry search
LOOP_MATCHER = ScanMatcherConfig(
    beams=120, max_range=15.0, max_dist=0.5, search_xy=1.0, search_xy_step=0.1, search_theta=0.4,
    search_theta_step=0.035, score_sigma=0.1, coarse_margin=0.0, huber_delta=0.05, iterations=20,
    inlier_distance=0.1,
)


class SlamConfig(Section):
    """The SLAM pipeline (scan-to-submap front end, loop closure, pose graph, log-odds grid)."""

    resolution: float = Field(0.05, ge=0.01, le=0.5, description="[m/cell] of the built map and the submaps")
    match_resolution: float = Field(
        0.05, ge=0.005, le=0.2, description="[m/cell] of the front end's submap likelihood field"
    )
    motion_filter_distance: float = Field(
        0.0, ge=0.0, le=5.0, description="[m] odometry travel since the last matched scan before a scan is matched "
        "(Cartographer's motion filter; 0.1 m helped Freiburg 079, 0.25 m did not, and with either Intel's map "
        "broke: see the README); the scans between are placed by odometry, only used for the map; all three 0 "
        "(default): match every scan"
    )
    motion_filter_angle: float = Field(
        0.0, ge=0.0, le=3.2, description="[rad] or this odometry rotation since the last matched scan (0: not checked)"
    )
    motion_filter_time: float = Field(
        0.0, ge=0.0, le=600.0, description="[s] or this long since the last matched scan (0: not checked)"
    )
    keyframe_distance: float = Field(0.2, gt=0.0, le=5.0, description="[m] travel that makes a new keyframe")
    keyframe_angle: float = Field(0.2, gt=0.0, le=3.2, description="[rad] rotation that makes a new keyframe")
    submap_keyframes: int = Field(20, ge=1, le=500, description="recent keyframes that form the matching submap")
    submap_radius: float = Field(8.0, gt=1.0, le=50.0, description="[m] half-side of the submap around the robot")
    submap_every: int = Field(1, ge=1, le=50, description="keyframes between rebuilds of the submap")
    min_match_score: float = Field(0.3, ge=0.0, le=1.0, description="front-end match score below which odometry is kept")
    retry_below_score: float = Field(
        0.3, ge=0.0, le=1.0, description="front-end match score below which the scan is matched once more with the "
        "wider retry_search_* window (an odometry step off by more than the front end's 0.12 rad search: ACES, "
        "seed 3, see the README); 0: no retry"
    )
    retry_search_theta: float = Field(
        0.6, gt=0.0, le=0.8, description="[rad] half-width of the retry's heading search (in 0.035 rad steps)"
    )
    retry_search_xy: float = Field(
        0.3, ge=0.0, le=1.0, description="[m] half-width of the retry's search in x and y (in 0.05 m steps)"
    )
    retry_min_gain: float = Field(
        0.1, ge=0.0, le=1.0, description="score by which the retry's match must beat the first one to replace it "
        "(and it must reach min_match_score)"
    )
    prior_sigma_xy: float = Field(
        0.005, ge=0.0, le=1.0, description="[m] std dev of the odometry prediction per scan in the front end's "
        "refinement (a motion prior: along a corridor the walls do not fix the pose); 0: no prior"
    )
    prior_sigma_theta: float = Field(
        0.005, gt=0.0, le=3.2, description="[rad] std dev of the odometry prediction's heading per scan"
    )
    prior_sigma_theta_per_m: float = Field(
        0.05, ge=0.0, le=10.0, description="[rad/m] added to the prior's heading std dev per metre driven (a wheel "
        "radius error of 1 % turns a 0.3 m wide base by 0.033 rad/m)"
    )
    prior_sigma_rel: float = Field(
        0.1, ge=0.0, le=10.0, description="added to the prior's std devs per unit of the scan's odometry motion "
        "([m/m], [rad/rad]): worn or slipping wheels"
    )
    max_range: float = Field(15.0, gt=0.5, le=80.0, description="[m] returns farther are neither matched nor mapped")
    map_range: float = Field(
        8.0, gt=0.5, le=80.0, description="[m] returns farther only clear the cells up to it in the map (GMapping's "
        "maxUrange): a lidar's far returns scatter (1 % of range) and graze far walls"
    )
    odom_sigma_xy: float = Field(0.05, gt=0.0, le=5.0, description="[m] std dev of a keyframe edge, translation")
    odom_sigma_theta: float = Field(0.02, gt=0.0, le=3.2, description="[rad] std dev of a keyframe edge, heading")
    odom_information: Literal["isotropic", "match"] = Field(
        "isotropic", description="a keyframe edge's uncertainty: isotropic (odom_sigma_* in every direction) or shaped "
        "by the front end's match of the new keyframe (its ICP Hessian plus the motion prior: weak along a "
        "corridor's axis, odom_sigma_* in its best-fixed directions)"
    )
    loop_closure: bool = Field(True, description="search for loop closures and optimise the pose graph")
    loop_search_radius: float = Field(4.0, gt=0.0, le=50.0, description="[m] keyframes this near are candidates")
    loop_min_travel: float = Field(8.0, ge=0.0, le=1000.0, description="[m] path travelled since a candidate")
    loop_candidates: int = Field(2, ge=1, le=20, description="nearest candidates tried per searched keyframe")
    loop_every: int = Field(2, ge=1, le=100, description="search every n-th keyframe")
    loop_window: int = Field(10, ge=1, le=200, description="keyframes either side of a candidate in its local map")
    loop_min_score: float = Field(0.6, ge=0.0, le=1.0, description="match score a loop closure must reach")
    loop_min_inliers: float = Field(0.75, ge=0.0, le=1.0, description="inlier fraction a loop closure must reach")
    loop_min_unique: float = Field(
        0.05, ge=0.0, le=1.0, description="score by which a loop match's correlative search must beat its best "
        "position loop_unique_distance away: ambiguous matches (a corridor's repeating doors, a scan looking back "
        "along a corridor sliding into the map's part it overlaps) are refused; 0: not checked (Freiburg 079's "
        "closures 0.8-1.8 m off beat their rival by 0.005-0.034, those within 5 cm by a median of 0.23: README)"
    )
    loop_unique_distance: float = Field(
        0.4, gt=0.0, le=1.0, description="[m] positions farther than this from a loop match's best compete for "
        "uniqueness (the loop search spans ±1 m: beyond that there would be none, and the check would be off)"
    )
    loop_consistency_xy: float = Field(0.3, gt=0.0, le=5.0, description="[m] two closures agree within this")
    loop_consistency_theta: float = Field(0.06, gt=0.0, le=3.2, description="[rad] two closures agree within this")
    loop_consistency_window: int = Field(15, ge=1, le=500, description="keyframes between two agreeing closures")
    loop_sigma_xy: float = Field(0.05, gt=0.0, le=5.0, description="[m] std dev of a loop-closure edge, translation")
    loop_sigma_theta: float = Field(0.02, gt=0.0, le=3.2, description="[rad] std dev of a loop-closure edge, heading")
    loop_information: Literal["isotropic", "match"] = Field(
        "isotropic", description="a loop edge's uncertainty: isotropic (loop_sigma_* in every direction) or shaped "
        "by its match (weak along a corridor's axis, loop_sigma_* in its best-fixed directions; measured worse on "
        "Freiburg 079, see the README)"
    )
    optimise_every: int = Field(
        10, ge=1, le=1000, description="[keyframes] between two optimisations of the pose graph while new closures "
        "agree with the current poses (each within robust_scale std devs); one that disagrees is optimised at "
        "once; 1: after every search that closed a loop (Freiburg 079: 277 optimisations, 10: 110)"
    )
    loop_workers: int = Field(
        1, ge=0, le=1, description="worker processes that run an offline build's loop search beside its front end "
        "(the scans after a search that optimises the graph are matched again: the map is the same as with 0, "
        "all in one process; 1 suits 2 cores)"
    )
    robust_loss: Literal["huber", "cauchy", "soft_l1", "linear"] = Field("huber", description="scipy loss of edges")
    robust_scale: float = Field(3.0, gt=0.0, le=100.0, description="[std devs] where the robust loss bends")
    p_hit: float = Field(0.7, gt=0.5, lt=1.0, description="probability a beam's end cell is occupied")
    p_miss: float = Field(0.4, gt=0.0, lt=0.5, description="probability a passed cell is occupied")


class MappingConfig(Section):
    """The mapping service ([mapping]): where recordings and built maps go, the live map's rate, the pipeline."""

    recordings_dir: str = Field("recordings", description="MCAP recordings, relative to [server] data_dir")
    maps_dir: str = Field("maps", description="built maps (YAML + PGM), relative to [server] data_dir")
    record_to: str | None = Field(None, description="record the whole run to this MCAP file (mobika-server record)")
    record_overwrite: bool = Field(False, description="record_to may replace an existing file (record --overwrite)")
    live_rate: float = Field(2.0, gt=0.0, le=20.0, description="[Hz] live map updates published while recording")
    flush_interval: float = Field(
        2.0, gt=0.0, le=60.0, description="[s] at most this long between flushes of a recording to the disk "
        "(chunk closed, written, fsync'd): a recording killed mid-way loses at most its last seconds"
    )
    flush_bytes: int = Field(
        256 * 1024, ge=4096, le=64 * 1024 * 1024, description="[bytes] a recording's chunk is also flushed when "
        "it holds this much (before compression)"
    )
    recordings_keep_days: float = Field(
        30.0, ge=0, le=3650, description="[days] a recording not written for longer is deleted (they show the home "
        "and where its residents went); 0: kept however old"
    )
    recordings_max_bytes: int = Field(
        20 * 1024**3, ge=0, le=16 * 1024**4, description="[bytes] all recordings together take this at most: "
        "the oldest are deleted beyond it (never the one being written); 0: no cap"
    )
    slam: SlamConfig = SlamConfig()
