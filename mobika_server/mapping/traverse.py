"""The grid cells straight segments pass through, exactly (every cell entered), many segments at once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Traversal:
    """Per segment (rows of the arrays), the cells it enters: row and column indices, the segment parameter t in
    [0, 1] where it enters each (0 for the start cell), and which entries are real (the rest pad the arrays)."""

    rows: np.ndarray  # (R, K) int
    cols: np.ndarray  # (R, K) int
    t: np.ndarray  # (R, K) float
    valid: np.ndarray  # (R, K) bool

    def hits(self, mask: np.ndarray, counted: np.ndarray | None = None) -> np.ndarray:
        """Per segment: True if it enters a True cell of ``mask`` (cells off the grid are not), among the entries
        ``counted`` (R, K) selects if given."""
        h, w = mask.shape
        inside = self.valid & (self.rows >= 0) & (self.rows < h) & (self.cols >= 0) & (self.cols < w)
        if counted is not None:
            inside &= counted
        rows = np.minimum(np.maximum(self.rows, 0), h - 1)  # np.clip's Python wrapper costs more than the clipping
        hit = mask[rows, np.minimum(np.maximum(self.cols, 0), w - 1)] & inside
        return hit.any(axis=1)


def segment_cells(x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray) -> Traversal:
    """The cells each segment (x0, y0) -> (x1, y1) passes through, in grid coordinates (cell [r, c] covers
    c <= x < c + 1, r <= y < r + 1): its start cell and every cell it enters across a vertical or a horizontal
    grid line (Amanatides and Woo's traversal, all crossings at once). Exact up to a segment through a grid point,
    which enters one of the two cells meeting there; a sampled march can skip a cell's corner (a one-cell diagonal
    wall let 217 of 300 sight lines through at half-cell samples)."""
    x0, y0, x1, y1 = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x0, y0, x1, y1))
    dx, dy = x1 - x0, y1 - y0
    fx0, fy0 = np.floor(x0), np.floor(y0)
    nx = np.abs(np.floor(x1) - fx0).astype(np.int64)  # vertical grid lines crossed
    ny = np.abs(np.floor(y1) - fy0).astype(np.int64)  # horizontal grid lines crossed
    cx = _crossings(x0, fx0, dx, nx, y0, dy)
    cy = _crossings(y0, fy0, dy, ny, x0, dx)
    start_r, start_c = fy0.astype(np.int64)[:, None], fx0.astype(np.int64)[:, None]
    ones = np.ones_like(start_r, dtype=bool)
    rows = np.concatenate((start_r, cx[1], cy[0]), axis=1)
    cols = np.concatenate((start_c, cx[0], cy[1]), axis=1)
    t = np.concatenate((np.zeros(start_r.shape), cx[2], cy[2]), axis=1)
    valid = np.concatenate((ones, cx[3], cy[3]), axis=1)
    return Traversal(rows, cols, t, valid)


def _crossings(
    a0: np.ndarray, fa0: np.ndarray, da: np.ndarray, n: np.ndarray, b0: np.ndarray, db: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Crossings of the grid lines a = const: the entered cell's index along a and along b, t, valid; (R, max n)."""
    k = np.arange(1, int(n.max(initial=0)) + 1)[None, :]
    valid = k <= n[:, None]
    step = np.where(da >= 0, 1.0, -1.0)[:, None]
    line = fa0[:, None] + np.where(step > 0, k, 1 - k)  # the grid line crossed
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(valid, (line - a0[:, None]) / da[:, None], 1.0)
    t = np.fmax(np.fmin(t, 1.0), 0.0)  # fmin: nan -> 1
    cell_a = (fa0[:, None] + step * k).astype(np.int64)
    cell_b = np.floor(b0[:, None] + t * db[:, None]).astype(np.int64)
    return cell_a, cell_b, t, valid
