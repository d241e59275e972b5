"""One-shot Lee wavefront: exact 8-connected path lengths [cells] from one source cell to many target cells, in
octile lengths (diagonal √2) or, as the paper's BFS, in steps (diagonal 1)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mobika_server.grid_transforms import label
from mobika_server.planning import compiled

_STEPS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
_LENGTHS = np.array([math.hypot(dr, dc) for dr, dc in _STEPS])
_UNIT = np.ones(len(_STEPS))  # the paper's Lee/BFS: every step, diagonal too, counts 1
_BLOCK = 256  # graph rows are laid out in blocks of this many nodes
_SPLITS = 1  # targets are split in halves this many times (2**_SPLITS ellipses)

Box = tuple[int, int, int, int]  # row0, row1, col0, col1 (half-open)


@dataclass(frozen=True, slots=True)
class Wavefront:
    """Path lengths [cells] to the targets (inf: unreached within the limit), cells searched, passes."""

    lengths: np.ndarray
    cells: int
    passes: int


def path_lengths(
    free: np.ndarray, source: tuple[int, int], rows: np.ndarray, cols: np.ndarray, limit: float, slack: float
) -> Wavefront:
    """Shortest 8-connected path lengths [cells] (straight step 1, diagonal √2) from ``source`` to the cells
    (rows, cols) through ``free`` cells, from one wavefront for all of them; lengths above ``limit`` [cells] are inf.

    The source may itself be non-free (the robot is where it is). The wavefront is a bounded Dijkstra (compiled, or
    scipy's without the extension), cut at ``limit``, on the free cells of a region Ω: the union of a few ellipses
    {p : |source − p| + |p − m| <= S}, one per group of nearby targets (m: the group's centre). A path no longer
    than S − |target − m| lies inside its ellipse, so a target whose length is that short is final, and so is one
    whose connected component (in the region's bounding box) neither leaves Ω nor touches an open side of the box. S
    starts where every target is final in free space (its length there is its octile distance) plus ``slack``
    [cells] for detours. Where a target is not yet final, its group's S grows to the length found (or doubles if
    none was, at most up to the limit) and the next pass continues from the final cells, so the result always equals
    a wavefront over the whole grid.
    """
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    sr, sc = int(source[0]), int(source[1])
    if not rows.size:
        return Wavefront(np.zeros(0), 0, 0)
    groups = _groups(rows, cols)
    index = np.empty(rows.size, dtype=np.int64)
    centers = np.empty((len(groups), 2))
    for g, members in enumerate(groups):
        index[members] = g
        r, c = rows[members], cols[members]
        centers[g] = ((r.min() + r.max()) / 2.0, (c.min() + c.max()) / 2.0)
    to_center = np.hypot(rows - centers[index, 0], cols - centers[index, 1])
    dr, dc = np.abs(rows - sr), np.abs(cols - sc)
    need = np.maximum(dr, dc) + (math.sqrt(2.0) - 1.0) * np.minimum(dr, dc) + to_center + slack
    span = np.hypot(dr, dc) + to_center + 1.0  # every target lies well inside its ellipse
    last = np.array([limit + to_center[m].max() for m in groups])
    reach = np.maximum(np.minimum([need[m].max() for m in groups], last), [span[m].max() for m in groups])
    cells, passes, known = 0, 0, None
    while True:
        passes += 1
        box, inside = _region(free.shape, (sr, sc), centers, reach)
        dist = _distances(free, box, inside, (sr, sc), limit, None if known is None else _rebox(known, box))
        cells += inside.size
        lengths = dist[rows - box[0], cols - box[2]]
        open_ = ~(lengths <= reach[index] - to_center) & (reach[index] < last[index])
        lost = open_ & ~np.isfinite(lengths)
        if lost.any():
            open_[lost] = _leaks(free, box, inside, (sr, sc), rows[lost], cols[lost])
        if not open_.any():
            return Wavefront(lengths, cells, passes)
        known = (box, dist, _final(box, dist, centers, reach))
        found = np.where(np.isfinite(lengths), lengths + to_center, 2.0 * reach[index])
        for g in np.unique(index[open_]):
            grow = float(found[open_ & (index == g)].max())
            reach[g] = min(max(grow, reach[g] + 1.0), last[g])


def step_lengths(
    free: np.ndarray, source: tuple[int, int], rows: np.ndarray, cols: np.ndarray, limit: float, slack: float
) -> Wavefront:
    """Like :func:`path_lengths` but counting steps as the paper's Lee/BFS does (a diagonal step is 1 too).

    A path of at most ``limit`` steps stays within Chebyshev distance ``limit`` of the source, so one Dijkstra
    (unit weights: a BFS) over that square of the grid is exact; ``slack`` is not needed.
    """
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    if not rows.size:
        return Wavefront(np.zeros(0), 0, 0)
    sr, sc = int(source[0]), int(source[1])
    n = math.ceil(limit) + 1
    h, w = free.shape
    box = (max(sr - n, 0), min(sr + n + 1, h), max(sc - n, 0), min(sc + n + 1, w))
    inside = np.ones((box[1] - box[0], box[3] - box[2]), dtype=bool)
    dist = _distances(free, box, inside, (sr, sc), limit, None, _UNIT)
    r, c = rows - box[0], cols - box[2]
    ok = (r >= 0) & (r < inside.shape[0]) & (c >= 0) & (c < inside.shape[1])
    lengths = np.full(rows.size, np.inf)
    lengths[ok] = dist[r[ok], c[ok]]
    return Wavefront(lengths, inside.size, 1)


def _groups(rows: np.ndarray, cols: np.ndarray) -> list[np.ndarray]:
    """The targets split _SPLITS times into halves across the longer side of each half's bounding box."""
    groups = [np.arange(rows.size)]
    for _ in range(_SPLITS):
        halves = []
        for members in groups:
            if members.size < 2:
                halves.append(members)
                continue
            r, c = rows[members], cols[members]
            order = np.argsort(r if np.ptp(r) >= np.ptp(c) else c, kind="stable")
            halves += [members[order[: members.size // 2]], members[order[members.size // 2 :]]]
        groups = halves
    return groups


def _region(
    shape: tuple[int, int], source: tuple[int, int], centers: np.ndarray, reach: np.ndarray
) -> tuple[Box, np.ndarray]:
    """The bounding box of Ω (clipped to the grid) and a mask in it holding Ω (rounded outwards, row by row)."""
    sr, sc = source
    h, w = shape
    shapes, boxes = [], []
    for (pr, pc), s in zip(centers, reach):
        dr, dc = pr - sr, pc - sc
        focal = math.hypot(dr, dc)
        a = max(float(s), focal) / 2.0
        b = max(math.sqrt(max(a * a - focal * focal / 4.0, 0.0)), 1e-6)
        ur, uc = (dr / focal, dc / focal) if focal > 0 else (1.0, 0.0)
        er, ec = math.hypot(a * ur, b * uc), math.hypot(a * uc, b * ur)
        mr, mc = (sr + pr) / 2.0, (sc + pc) / 2.0
        shapes.append((mr, mc, a, b, ur, uc))
        boxes.append((math.floor(mr - er), math.ceil(mr + er) + 1, math.floor(mc - ec), math.ceil(mc + ec) + 1))
    box = (max(min(b[0] for b in boxes), 0), min(max(b[1] for b in boxes), h),
           max(min(b[2] for b in boxes), 0), min(max(b[3] for b in boxes), w))
    cols = np.arange(box[2], box[3], dtype=float)
    inside = np.zeros((box[1] - box[0], box[3] - box[2]), dtype=bool)
    for mr, mc, a, b, ur, uc in shapes:
        # ((p − m)·u / a)² + ((p − m)·v / b)² <= 1 with v ⟂ u: a quadratic in the column offset for each row
        y = np.arange(box[0], box[1], dtype=float) - mr
        qa = (uc / a) ** 2 + (ur / b) ** 2
        qb = 2.0 * y * ur * uc * (1.0 / a**2 - 1.0 / b**2)
        disc = qb * qb - 4.0 * qa * (y * y * ((ur / a) ** 2 + (uc / b) ** 2) - 1.0)
        root = np.sqrt(np.maximum(disc, 0.0))
        lo = np.where(disc >= 0.0, np.floor(mc + (-qb - root) / (2.0 * qa)) - 1.0, np.inf)
        hi = np.ceil(mc + (-qb + root) / (2.0 * qa)) + 1.0
        if compiled.gridsearch is not None:
            compiled.gridsearch.spans(inside, lo, hi, box[2])
        else:
            inside |= (cols >= lo[:, None]) & (cols <= hi[:, None])
    return box, inside


def _distances(
    free: np.ndarray,
    box: Box,
    inside: np.ndarray,
    source: tuple[int, int],
    limit: float,
    known: tuple[np.ndarray, np.ndarray] | None,
    step_lengths: np.ndarray = _LENGTHS,
) -> np.ndarray:
    """Dijkstra from ``source`` over the 8-connected graph of the free cells of Ω [cells, inf unreached].

    With ``known`` (a mask of cells whose lengths are already final, and those lengths) the search starts from the
    known cells at their lengths and never re-enters them. The compiled bounded Dijkstra (``_gridsearch.c``) when
    built, else scipy's on a graph built here (:func:`_scipy_distances`): the same lengths to the last bit.
    """
    if compiled.gridsearch is None:
        return _scipy_distances(free, box, inside, source, limit, known, step_lengths)
    r0, r1, c0, c1 = box
    ok = free[r0:r1, c0:c1] & inside
    dist = np.empty(ok.shape)
    if known is None:
        ok[source[0] - r0, source[1] - c0] = True
        seeds = np.array([(source[0] - r0) * ok.shape[1] + source[1] - c0], dtype=np.int64)
        lengths = np.zeros(1)
    else:
        ok &= ~known[0]
        seeds = np.flatnonzero(known[0])
        lengths = known[1].ravel()[seeds]
    compiled.gridsearch.dijkstra(ok, dist, seeds, lengths, float(step_lengths[1]), float(step_lengths[0]),
                                 limit + 1e-9)
    if known is not None:
        np.copyto(dist, known[1], where=known[0])
    return dist


def _scipy_distances(free: np.ndarray, box: Box, inside: np.ndarray, source: tuple[int, int], limit: float,
                     known: tuple[np.ndarray, np.ndarray] | None, step_lengths: np.ndarray = _LENGTHS) -> np.ndarray:
    """:func:`_distances` by scipy's Dijkstra, laid out on the padded box: every cell is a node with eight edge
    slots, a slot into a blocked cell weighs inf; with ``known``, a virtual start node is joined to the known cells
    next to unknown ones by their lengths."""
    r0, r1, c0, c1 = box
    h, w = r1 - r0, c1 - c0
    stride = w + 2
    n = (h + 2) * stride
    ok = np.zeros(n + 2 * stride + 2, dtype=bool)
    view = ok[stride + 1 : stride + 1 + n].reshape(h + 2, stride)[1:-1, 1:-1]
    np.logical_and(free[r0:r1, c0:c1], inside, out=view)
    start = (source[0] - r0 + 1) * stride + source[1] - c0 + 1
    if known is None:
        ok[stride + 1 + start] = True
    else:
        view &= ~known[0]
    offsets = np.array([dr * stride + dc for dr, dc in _STEPS], dtype=np.int32)
    seeds = np.zeros(0, dtype=np.int64)
    if known is not None:
        final = np.zeros(n, dtype=bool)
        final.reshape(h + 2, stride)[1:-1, 1:-1] = known[0]
        beside = np.zeros(n, dtype=bool)
        for off in offsets:
            beside |= ok[stride + 1 + off : stride + 1 + off + n]
        seeds = np.flatnonzero(final & beside)
    blocks = (n + seeds.size // 8 + 1) // _BLOCK + 1  # the spare rows hold the virtual start node's edges
    edge = np.zeros((blocks * _BLOCK, 8), dtype=bool)
    for k, off in enumerate(offsets):
        edge[:n, k] = ok[stride + 1 + off : stride + 1 + off + n]
    pattern = np.arange(8 * _BLOCK, dtype=np.int32) // 8 + np.tile(offsets, _BLOCK)
    heads = (pattern + np.arange(0, blocks * _BLOCK, _BLOCK, dtype=np.int32)[:, None]).ravel()
    np.clip(heads[: 8 * (stride + 1)], 0, n, out=heads[: 8 * (stride + 1)])
    np.clip(heads[8 * (n - stride - 1) :], 0, n, out=heads[8 * (n - stride - 1) :])
    with np.errstate(divide="ignore"):
        weights = np.divide(np.tile(step_lengths, _BLOCK), edge.reshape(blocks, 8 * _BLOCK)).ravel()
    indptr = np.arange(0, 8 * n + 9, 8, dtype=np.int32)
    if known is not None:
        row, col = np.divmod(seeds, stride)
        heads[8 * n : 8 * n + seeds.size] = seeds
        weights[8 * n : 8 * n + seeds.size] = known[1][row - 1, col - 1]
        indptr[-1] = 8 * n + seeds.size
        start = n
    from scipy.sparse import csr_matrix  # loaded with the first approach, not at start
    from scipy.sparse.csgraph import dijkstra

    graph = csr_matrix((weights[: indptr[-1]], heads[: indptr[-1]], indptr), shape=(n + 1, n + 1))
    dist = dijkstra(graph, indices=start, limit=limit + 1e-9)[:n].reshape(h + 2, stride)[1:-1, 1:-1]
    if known is not None:
        np.copyto(dist, known[1], where=known[0])
    return dist


def _final(box: Box, dist: np.ndarray, centers: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Cells whose length is final: no longer than some ellipse's S − |p − m| (every such path lies inside it)."""
    final = np.zeros(dist.shape, dtype=bool)
    for (pr, pc), s in zip(centers, reach):
        spare = s - dist
        dr2 = (np.arange(box[0], box[1], dtype=float) - pr) ** 2
        dc2 = (np.arange(box[2], box[3], dtype=float) - pc) ** 2
        final |= (spare >= 0.0) & (dr2[:, None] + dc2[None, :] <= spare * spare)
    return final


def _rebox(known: tuple[Box, np.ndarray, np.ndarray], box: Box) -> tuple[np.ndarray, np.ndarray]:
    """The previous pass's final cells (mask, lengths) placed in the new box, which holds the old one."""
    old, dist, final = known
    h, w = box[1] - box[0], box[3] - box[2]
    sl = (slice(old[0] - box[0], old[1] - box[0]), slice(old[2] - box[2], old[3] - box[2]))
    mask, lengths = np.zeros((h, w), dtype=bool), np.full((h, w), np.inf)
    mask[sl], lengths[sl] = final, dist
    return mask, lengths


def _leaks(
    free: np.ndarray, box: Box, inside: np.ndarray, source: tuple[int, int], rows: np.ndarray, cols: np.ndarray
) -> np.ndarray:
    """Targets a path leaving Ω might still reach: their free component in the box and the source's both reach
    outside Ω or an open side of the box (otherwise the wavefront in Ω has seen every path to them)."""
    h, w = free.shape
    r0, r1, c0, c1 = box
    window = free[r0:r1, c0:c1].copy()
    window[source[0] - r0, source[1] - c0] = True
    labels, _ = label(window, diagonal=True)
    outside = ~inside
    outside[0, :] |= r0 > 0
    outside[-1, :] |= r1 < h
    outside[:, 0] |= c0 > 0
    outside[:, -1] |= c1 < w
    leaking = np.unique(labels[outside & window])
    if not np.isin(labels[source[0] - r0, source[1] - c0], leaking):
        return np.zeros(rows.shape, dtype=bool)
    return np.isin(labels[rows - r0, cols - c0], leaking[leaking > 0])
