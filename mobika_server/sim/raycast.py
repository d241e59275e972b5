"""Vectorised ray casting: first wall-cell entry on a grid, convex prisms and vertical cylinders (exact)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..geometry import wrap_angles
from ..grid_transforms import distance_transform_edt
from .body import Cylinder, Prism

MARCH_STEPS = 6  # sphere-tracing iterations before exact crossing traversal


class WallGrid:
    """A boolean wall grid [row, col] with a conservative clearance raster, cast against exactly."""

    def __init__(self, occ: np.ndarray, resolution: float, origin: tuple[float, float]) -> None:
        self.occ, self.resolution, self.origin = occ, resolution, origin
        self.has_walls = bool(occ.any())
        if self.has_walls:
            self.clearance = np.maximum(distance_transform_edt(~occ) * resolution - 1.5 * resolution, 0.0)
        else:
            self.clearance = np.full(occ.shape, np.inf)

    def free_radius(self, x: float, y: float) -> float:
        """A radius [m] around (x, y) that no wall cell reaches into (0 off the grid)."""
        r = int(np.floor((y - self.origin[1]) / self.resolution))
        c = int(np.floor((x - self.origin[0]) / self.resolution))
        rows, cols = self.occ.shape
        return float(self.clearance[r, c]) if 0 <= r < rows and 0 <= c < cols else 0.0

    def first_hit(self, x0: float, y0: float, dx: np.ndarray, dy: np.ndarray, t_max: np.ndarray | float) -> np.ndarray:
        """Ray parameter t of the first entry into a wall cell along (x0, y0) + t (dx, dy).

        Every traversed cell is entered through a vertical or a horizontal grid line, so the first hit is the
        earlier of the first wall cell entered across each family of lines; crossings inside the free radius
        around the origin are skipped. Returns inf where nothing is hit up to t_max (or off the grid), 0 if the
        ray starts in a wall cell.
        """
        occ, res = self.occ, self.resolution
        rows, cols = occ.shape
        gx, gy = (x0 - self.origin[0]) / res, (y0 - self.origin[1]) / res
        n = dx.shape[0]
        if not (0.0 <= gx < cols and 0.0 <= gy < rows):
            return np.full(n, np.inf)
        if occ[int(gy), int(gx)]:
            return np.zeros(n)
        if not self.has_walls:
            return np.full(n, np.inf)
        ux, uy = dx / res, dy / res
        with np.errstate(divide="ignore", invalid="ignore"):
            exit_x = np.where(ux > 0, (cols - gx) / ux, np.where(ux < 0, -gx / ux, np.inf))
            exit_y = np.where(uy > 0, (rows - gy) / uy, np.where(uy < 0, -gy / uy, np.inf))
        limit = np.minimum(np.minimum(exit_x, exit_y), t_max)
        skip = self._march(x0, y0, dx, dy, limit)
        out = np.full(n, np.inf)
        near = np.nonzero(~(skip > limit))[0]  # a ray marched past its limit provably hits no wall cell
        if near.size < n:
            ux, uy, skip, limit = ux[near], uy[near], skip[near], limit[near]
        hits = np.full(near.size, np.inf)
        _first_crossing_hits(occ, gx, gy, ux, uy, skip, limit, hits, along_cols=True)
        _first_crossing_hits(occ, gy, gx, uy, ux, skip, limit, hits, along_cols=False)
        out[near] = hits
        return out

    def _march(self, x0: float, y0: float, dx: np.ndarray, dy: np.ndarray, limit: np.ndarray) -> np.ndarray:
        """Per ray, a parameter up to which the ray provably stays in free space (sphere tracing on clearance)."""
        speed = np.hypot(dx, dy)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.full(dx.shape, self.free_radius(x0, y0)) / speed
        rows, cols = self.occ.shape
        res, (ox, oy) = self.resolution, self.origin
        live = np.nonzero(t < limit)[0]
        for _ in range(MARCH_STEPS):
            if live.size == 0:
                break
            tl = t[live]
            r = np.minimum(np.maximum(((y0 + tl * dy[live] - oy) / res).astype(np.intp), 0), rows - 1)
            c = np.minimum(np.maximum(((x0 + tl * dx[live] - ox) / res).astype(np.intp), 0), cols - 1)
            step = self.clearance[r, c] / speed[live]
            t[live] = tl + step
            live = live[(step > 0.0) & (t[live] < limit[live])]
        return t


def _first_crossing_hits(
    occ: np.ndarray,
    g: float,
    g_across: float,
    u: np.ndarray,
    u_across: np.ndarray,
    skip: np.ndarray,
    limit: np.ndarray,
    out: np.ndarray,
    along_cols: bool,
) -> None:
    """Update ``out`` with the first wall cell entered across the grid lines normal to one axis, after ``skip``."""
    size, size_across = (occ.shape[1], occ.shape[0]) if along_cols else occ.shape
    idx = np.nonzero(u != 0.0)[0]
    s = np.sign(u[idx]).astype(np.intp)
    first = np.where(s > 0, np.floor(g) + 1.0, np.floor(g))
    t0 = (first - g) / u[idx]
    dt = 1.0 / np.abs(u[idx])
    k = np.fmin(np.fmax(np.ceil((skip[idx] - t0) / dt), 0.0), 2.0**40).astype(np.intp)  # fmax: nan -> 0
    cell0 = first.astype(np.intp) + np.where(s > 0, 0, -1)
    ua = u_across[idx]
    lim = np.minimum(limit[idx], out[idx])
    keep = t0 + dt * k <= lim
    idx, s, t0, dt, k, cell0, ua, lim = (a[keep] for a in (idx, s, t0, dt, k, cell0, ua, lim))
    chunk = 4  # most rays end within a few cells of the marched point; the grazing ones take 32, then 256 more
    while idx.size:
        ks = k[:, None] + np.arange(chunk)
        t = t0[:, None] + dt[:, None] * ks
        along = cell0[:, None] + s[:, None] * ks
        across = np.floor(g_across + t * ua[:, None]).astype(np.intp)
        valid = (t <= lim[:, None]) & (along >= 0) & (along < size) & (across >= 0) & (across < size_across)
        np.minimum(np.maximum(along, 0, out=along), size - 1, out=along)  # np.clip's Python wrapper costs more
        np.minimum(np.maximum(across, 0, out=across), size_across - 1, out=across)
        cells = (occ[across, along] if along_cols else occ[along, across]) & valid
        hit = cells.any(axis=1)
        j = cells.argmax(axis=1)
        hit_rows = np.nonzero(hit)[0]
        out[idx[hit_rows]] = np.minimum(out[idx[hit_rows]], t[hit_rows, j[hit_rows]])
        k = k + chunk
        chunk *= 8
        more = ~hit & (t0 + dt * k <= lim)
        idx, s, t0, dt, k, cell0, ua, lim = (a[more] for a in (idx, s, t0, dt, k, cell0, ua, lim))


@dataclass(frozen=True, slots=True, eq=False)
class PrismSet:
    """Convex prisms packed for casting: per-edge start vertices and outward normals (P, M, 2), z ranges (P,).

    Polygons with fewer than M edges repeat their first edge, which adds no constraint.
    """

    verts: np.ndarray
    normals: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    centre: np.ndarray
    radius: np.ndarray

    @classmethod
    def pack(cls, prisms: Sequence[Prism]) -> PrismSet:
        m = max((len(p) for p, _, _ in prisms), default=3)
        verts = np.zeros((len(prisms), m, 2))
        normals = np.zeros((len(prisms), m, 2))
        for i, (poly, _, _) in enumerate(prisms):
            e = np.roll(poly, -1, axis=0) - poly
            nrm = np.column_stack((e[:, 1], -e[:, 0]))
            pad = m - len(poly)
            verts[i] = np.vstack((poly, np.repeat(poly[:1], pad, axis=0)))
            normals[i] = np.vstack((nrm, np.repeat(nrm[:1], pad, axis=0)))
        z = np.array([(a, b) for _, a, b in prisms], dtype=float).reshape(-1, 2)
        centre = np.array([p.mean(axis=0) for p, _, _ in prisms]).reshape(-1, 2)
        radius = np.array([np.linalg.norm(p - c, axis=1).max() for (p, _, _), c in zip(prisms, centre)])
        return cls(verts, normals, z[:, 0].copy(), z[:, 1].copy(), centre, radius.reshape(-1))

    def __len__(self) -> int:
        return int(self.z0.shape[0])

    def select(self, keep: np.ndarray) -> PrismSet:
        return PrismSet(
            self.verts[keep], self.normals[keep], self.z0[keep], self.z1[keep], self.centre[keep], self.radius[keep]
        )


def _z_slab(z0: np.ndarray, z1: np.ndarray, oz: float, dz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameter interval (N, P) in which oz + t dz lies within [z0, z1]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (z0[None, :] - oz) / dz[:, None]
        tb = (z1[None, :] - oz) / dz[:, None]
    return np.minimum(ta, tb), np.maximum(ta, tb)


class RayFan:
    """A sensor's fixed ray directions sorted by body-frame azimuth, for culling prisms by bearing."""

    def __init__(self, bx: np.ndarray, by: np.ndarray) -> None:
        azimuth = np.arctan2(by, bx)
        self.order = np.argsort(azimuth, kind="stable")
        self.azimuth = azimuth[self.order]
        self.horizontal = np.hypot(bx, by)  # [m] horizontal travel per unit ray parameter, per ray

    def pairs(
        self, ps: PrismSet, ox: float, oy: float, heading: float, t_max: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(ray, prism) index pairs whose horizontal ray, within t_max, may reach the prism's bounding circle;
        ``heading`` [rad] is the sensor body's yaw in the map frame."""
        if len(ps) == 0:
            return np.zeros(0, np.intp), np.zeros(0, np.intp)
        ddx, ddy = ps.centre[:, 0] - ox, ps.centre[:, 1] - oy
        dist = np.hypot(ddx, ddy)
        rel = wrap_angles(np.arctan2(ddy, ddx) - heading)
        with np.errstate(divide="ignore", invalid="ignore"):
            spread = np.where(dist > ps.radius, np.arcsin(np.clip(ps.radius / dist, 0.0, 1.0)) + 1e-9, np.pi)
        lo = np.where(spread >= np.pi, -np.pi, rel - spread)
        hi = np.where(spread >= np.pi, np.pi, rel + spread)
        pi, inf, low_wraps, high_wraps = np.pi, np.inf, lo < -np.pi, hi > np.pi
        a = np.concatenate((np.maximum(lo, -pi), np.where(low_wraps, lo + 2 * pi, inf), np.where(high_wraps, -pi, inf)))
        b = np.concatenate((np.minimum(hi, pi), np.where(low_wraps, pi, -inf), np.where(high_wraps, hi - 2 * pi, -inf)))
        pid = np.tile(np.arange(len(ps)), 3)
        i0 = np.searchsorted(self.azimuth, a, side="left")
        counts = np.maximum(np.searchsorted(self.azimuth, b, side="right") - i0, 0)
        total = int(counts.sum())
        pid = np.repeat(pid, counts)
        starts = np.repeat(np.cumsum(counts) - counts, counts)
        rid = self.order[np.arange(total) - starts + np.repeat(i0, counts)]
        reach = np.broadcast_to(t_max, self.horizontal.shape)[rid] * self.horizontal[rid]
        keep = reach >= dist[pid] - ps.radius[pid]
        return rid[keep], pid[keep]


def prism_hits(
    ps: PrismSet,
    origin: tuple[float, float, float],
    dx: np.ndarray,
    dy: np.ndarray,
    dz: np.ndarray | None,
    t_max: np.ndarray | float,
    pairs: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """First ray parameter t >= 0 at which each ray o + t d enters a prism (Cyrus-Beck), inf if none up to t_max.

    Only the given (ray, prism) ``pairs`` are tested. With dz None the rays are horizontal and every prism is
    taken to span the ray height.
    """
    out = np.full(dx.shape[0], np.inf)
    rid, pid = pairs
    if rid.size == 0:
        return out
    ox, oy, oz = origin
    nx, ny = ps.normals[..., 0], ps.normals[..., 1]
    num = (nx * (ox - ps.verts[..., 0]) + ny * (oy - ps.verts[..., 1]))[pid]
    den = dx[rid, None] * nx[pid] + dy[rid, None] * ny[pid]
    with np.errstate(divide="ignore", invalid="ignore"):
        tk = -num / den
    t_in = np.where(den < 0.0, tk, -np.inf).max(axis=1)
    t_out = np.where(den >= 0.0, tk, np.inf).min(axis=1)
    if dz is not None:
        dzr = dz[rid]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta, tb = (ps.z0[pid] - oz) / dzr, (ps.z1[pid] - oz) / dzr
        t_in, t_out = np.maximum(t_in, np.minimum(ta, tb)), np.minimum(t_out, np.maximum(ta, tb))
    t_in = np.maximum(t_in, 0.0)
    t_out = np.minimum(t_out, np.broadcast_to(t_max, out.shape)[rid])
    hit = t_in <= t_out
    np.minimum.at(out, rid[hit], t_in[hit])
    return out


def pack_cylinders(cylinders: Sequence[Cylinder]) -> np.ndarray:
    """Cylinders as a (C, 5) array of cx, cy, r, z_min, z_max [m]."""
    return np.array(cylinders, dtype=float).reshape(-1, 5)


def _reachable(
    cyl: np.ndarray, ox: float, oy: float, dx: np.ndarray, dy: np.ndarray, t_max: np.ndarray | float
) -> np.ndarray:
    """Cylinders (C, 5) that some ray may enter within its t_max: the farthest horizontal reach of any ray is at
    least the distance to the cylinder's side, with a margin for rounding (a nan or inf reach keeps every one)."""
    with np.errstate(invalid="ignore"):
        reach = float(np.max(np.broadcast_to(t_max, dx.shape) * np.hypot(dx, dy), initial=0.0))
    gap = np.hypot(cyl[:, 0] - ox, cyl[:, 1] - oy) - cyl[:, 2]
    return ~(gap > reach + 1e-6 * (1.0 + reach))


def cylinder_hits(
    cyl: np.ndarray,
    origin: tuple[float, float, float],
    dx: np.ndarray,
    dy: np.ndarray,
    dz: np.ndarray | None,
    t_max: np.ndarray | float,
) -> np.ndarray:
    """First ray parameter t >= 0 at which each ray enters a vertical cylinder (C, 5), inf if none up to t_max."""
    n = dx.shape[0]
    ox, oy, oz = origin
    if cyl.shape[0]:
        cyl = cyl[_reachable(cyl, ox, oy, dx, dy, t_max)]
    if cyl.shape[0] == 0:
        return np.full(n, np.inf)
    rx, ry = ox - cyl[:, 0], oy - cyl[:, 1]
    a = (dx * dx + dy * dy)[:, None]
    b = dx[:, None] * rx + dy[:, None] * ry
    c = rx * rx + ry * ry - cyl[:, 2] ** 2
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        sq = np.sqrt(np.maximum(disc, 0.0))
        t_in = np.where(disc >= 0.0, (-b - sq) / a, np.inf)
        t_out = np.where(disc >= 0.0, (-b + sq) / a, -np.inf)
    vertical = a[:, 0] == 0.0
    if np.any(vertical):
        inside = c <= 0.0
        t_in[vertical] = np.where(inside, -np.inf, np.inf)
        t_out[vertical] = np.where(inside, np.inf, -np.inf)
    if dz is not None:
        lo, hi = _z_slab(cyl[:, 3], cyl[:, 4], oz, dz)
        t_in, t_out = np.maximum(t_in, lo), np.minimum(t_out, hi)
    t_in = np.maximum(t_in, 0.0)
    t_out = np.minimum(t_out, np.reshape(t_max, (-1, 1)))
    return np.where(t_in <= t_out, t_in, np.inf).min(axis=1)
