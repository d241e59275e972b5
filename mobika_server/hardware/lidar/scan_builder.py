"""Bins one revolution of clockwise device samples into a REP-103 LaserScan (pure, vectorised)."""

from __future__ import annotations

import math

import numpy as np

from ...messages import LaserScan, MountPose


def rep103_angles(angles_cw_deg: np.ndarray) -> np.ndarray:
    """Device angles [deg, clockwise from the device's 0°] to REP-103 angles [rad, CCW] in [-pi, pi)."""
    a = -np.radians(np.asarray(angles_cw_deg, dtype=np.float64))
    return np.mod(a + math.pi, 2.0 * math.pi) - math.pi


def bin_index(angles_rep: np.ndarray, beams: int) -> np.ndarray:
    """Index of the nearest beam (beam i at -pi + i * 2pi/beams) for REP-103 angles [rad]."""
    inc = 2.0 * math.pi / beams
    return np.floor((angles_rep + math.pi) / inc + 0.5).astype(np.int64) % beams


FILL_SPAN = 2.0  # [beams] widest gap between two samples across which an empty beam is filled
AGREE_ABS = 0.05  # [m] two returns agree when they differ by at most this much ...
AGREE_REL = 0.1  # ... or this fraction of the nearer one (a wall seen at a grazing angle)


def fill_holes(out: np.ndarray, empty: np.ndarray, angles_rep: np.ndarray, ranges_m: np.ndarray) -> None:
    """Fill ``out``'s empty beams in place from the samples (REP-103 angles [rad], ranges [m]) around them.

    Both neighbours returns that agree: linear interpolation in angle; both without a return: +inf; else nan.
    """
    beams = len(out)
    inc = 2.0 * math.pi / beams
    order = np.argsort(angles_rep, kind="stable")
    a, r = angles_rep[order], ranges_m[order]
    centre = -math.pi + np.flatnonzero(empty) * inc
    right = np.searchsorted(a, centre) % len(a)
    left = (right - 1) % len(a)
    d_right = np.mod(a[right] - centre, 2.0 * math.pi)
    d_left = np.mod(centre - a[left], 2.0 * math.pi)
    near = (d_left + d_right) <= FILL_SPAN * inc
    rl, rr = r[left], r[right]
    with np.errstate(invalid="ignore"):
        agree = np.isfinite(rl) & np.isfinite(rr) & (np.abs(rl - rr) <= np.maximum(AGREE_ABS, AGREE_REL * np.minimum(rl, rr)))
        w = np.where(d_left + d_right > 0, d_left / np.maximum(d_left + d_right, 1e-12), 0.5)
        value = np.where(agree, rl + w * (rr - rl), np.where(np.isposinf(rl) & np.isposinf(rr), np.inf, np.nan))
    out[np.flatnonzero(empty)] = np.where(near, value, np.nan)


def bin_scan(
    angles_cw_deg: np.ndarray,
    ranges_m: np.ndarray,
    beams: int,
    range_min: float,
    range_max: float,
    stamp: float,
    scan_time: float,
    mount: MountPose,
) -> LaserScan:
    """One revolution as a LaserScan over [-pi, pi) with ``beams`` beams.

    Sample semantics in ``ranges_m`` [m]: finite = a return, +inf = no return, nan = invalid measurement.
    A return closer than range_min is invalid (nan, as in the simulator), one beyond range_max is +inf.
    Several samples in one beam: the nearest return wins, else +inf if any sample saw nothing, else nan.
    A beam no sample fell into (samples a little sparser than beams, or drifting against them) takes its value
    from the nearest sample on either side when both lie within ``FILL_SPAN`` beams and agree (:func:`fill_holes`);
    otherwise it is nan (not measured in this revolution).
    """
    r = np.asarray(ranges_m, dtype=np.float64)
    idx = bin_index(rep103_angles(angles_cw_deg), beams)
    with np.errstate(invalid="ignore"):
        r = np.where(r > range_max, np.inf, r)
        r = np.where(r < range_min, np.nan, r)
    out = np.full(beams, np.nan)
    out[idx[np.isposinf(r)]] = np.inf
    finite = np.isfinite(r)
    best = np.full(beams, np.inf)
    np.minimum.at(best, idx[finite], r[finite])
    hit = np.isfinite(best)
    out[hit] = best[hit]
    empty = np.ones(beams, dtype=bool)
    empty[idx] = False
    if empty.any() and len(r):
        fill_holes(out, empty, rep103_angles(angles_cw_deg), r)
    return LaserScan(
        stamp=stamp,
        angle_min=-math.pi,
        angle_increment=2.0 * math.pi / beams,
        range_min=range_min,
        range_max=range_max,
        ranges=out,
        mount=mount,
        scan_time=scan_time,
    )


def ranges_at(scan: LaserScan, angles_cw_deg: np.ndarray) -> np.ndarray:
    """The inverse view, for emulators: ranges [m] of ``scan``'s nearest beams at device angles [deg, clockwise]."""
    n = len(scan.ranges)
    a = rep103_angles(angles_cw_deg)
    idx = np.floor((a - scan.angle_min) / scan.angle_increment + 0.5).astype(np.int64) % n
    return np.asarray(scan.ranges, dtype=np.float64)[idx]
