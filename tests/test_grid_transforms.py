"""The compiled grid transforms (_grid_transforms.c): built where CI runs, each exactly scipy.ndimage's answer."""

from __future__ import annotations

import os

import numpy as np
import pytest
from scipy import ndimage

from mobika_server import grid_transforms
from test_gridsearch import FALLBACK_ENV

compiled = pytest.mark.skipif(grid_transforms.compiled is None, reason="the _grid_transforms extension is not built")
SAMPLINGS = [None, 0.05, (0.3, 0.7), (1.0, 0.37), (2.5, 0.01)]
DENSITIES = [0.0, 0.01, 0.1, 0.5, 0.9, 0.99, 1.0]  # the share of non-zero cells: 0 all features, 1 none


@pytest.mark.skipif(os.environ.get(FALLBACK_ENV) == "1", reason=f"{FALLBACK_ENV}=1: the scipy fallback is intended")
def test_the_extension_is_built() -> None:
    assert grid_transforms.compiled is not None, "pip install -e . built no _grid_transforms: is a C compiler installed?"


def random_grids(seed: int, count: int, largest: int = 60):
    rng = np.random.default_rng(seed)
    for i in range(count):
        h, w = (int(v) for v in rng.integers(1, largest, size=2))
        yield i, rng.random((h, w)) < DENSITIES[i % len(DENSITIES)]


@compiled
@pytest.mark.parametrize("sampling", SAMPLINGS, ids=str)
def test_distances_and_nearest_cells_are_scipys_bit_for_bit(sampling) -> None:
    for _, grid in random_grids(1, 400):
        ref_dist, ref_idx = ndimage.distance_transform_edt(grid, sampling=sampling, return_indices=True)
        dist, idx = grid_transforms.distance_transform_edt(grid, sampling=sampling, return_indices=True)
        assert dist.dtype == ref_dist.dtype and idx.dtype == ref_idx.dtype and idx.shape == ref_idx.shape
        np.testing.assert_array_equal(dist, ref_dist)
        np.testing.assert_array_equal(idx, ref_idx)
        np.testing.assert_array_equal(grid_transforms.distance_transform_edt(grid, sampling=sampling), ref_dist)


@compiled
def test_large_and_degenerate_grids_and_views_give_scipys_distances() -> None:
    rng = np.random.default_rng(2)
    grids = [rng.random((700, 900)) > p for p in (0.0005, 0.3)]
    grids += [np.ones((1, 1), bool), np.zeros((1, 1), bool), np.ones((1, 40), bool), np.ones((40, 1), bool),
              np.ones((13, 17), bool), np.zeros((13, 17), bool), (rng.random((50, 60)) > 0.1)[5:40:2, ::3]]
    for grid in grids:
        ref = ndimage.distance_transform_edt(grid, return_indices=True)
        ours = grid_transforms.distance_transform_edt(grid, return_indices=True)
        for a, b in zip(ours, ref, strict=True):
            np.testing.assert_array_equal(a, b)
    assert grid_transforms.distance_transform_edt(np.ones((2, 3), bool))[1].tolist() == pytest.approx(
        [2.0, 5**0.5, 8**0.5])  # no zero cell at all: scipy's answer, as if from the cell (-1, 0)


@compiled
@pytest.mark.parametrize("diagonal", [False, True], ids=["4-connected", "8-connected"])
def test_labels_are_scipys_numbering_and_count(diagonal: bool) -> None:
    structure = np.ones((3, 3), dtype=bool) if diagonal else None
    for _, grid in random_grids(3, 400):
        ref, ref_n = ndimage.label(grid, structure=structure)
        labels, n = grid_transforms.label(grid, diagonal=diagonal)
        assert n == ref_n and labels.dtype == ref.dtype
        np.testing.assert_array_equal(labels, ref)
    arms = np.array([[1, 0, 1, 0, 1], [1, 0, 1, 0, 1], [1, 1, 1, 1, 1], [0, 0, 0, 0, 0], [1, 0, 0, 0, 1]], bool)
    labels, n = grid_transforms.label(arms, diagonal=diagonal)  # three arms joined only in the third row
    assert n == 3 and labels[:3].max() == 1 and labels[4].tolist() == [2, 0, 0, 0, 3]


@compiled
def test_row_dilation_is_scipys_maximum_filter1d_and_dilate_3x3_its_binary_dilation() -> None:
    for i, grid in random_grids(4, 400):
        u8 = grid.astype(np.uint8)
        for size in (1, 2, 3, 4, 7, 1 + i % 70):
            ref = ndimage.maximum_filter1d(u8, size, axis=1, mode="constant", cval=0).astype(bool)
            np.testing.assert_array_equal(grid_transforms.dilate_rows(u8, size), ref)
        np.testing.assert_array_equal(grid_transforms.dilate_3x3(grid), ndimage.binary_dilation(grid, np.ones((3, 3))))


def test_without_the_extension_scipy_computes_them(monkeypatch: pytest.MonkeyPatch) -> None:
    grid = np.random.default_rng(5).random((30, 40)) < 0.8
    ours = (grid_transforms.distance_transform_edt(grid, (0.5, 2.0), True), grid_transforms.label(grid, True),
            grid_transforms.dilate_rows(grid, 4))
    monkeypatch.setattr(grid_transforms, "compiled", None)
    theirs = (grid_transforms.distance_transform_edt(grid, (0.5, 2.0), True), grid_transforms.label(grid, True),
              grid_transforms.dilate_rows(grid, 4))
    for a, b in zip((*ours[0], *ours[1], ours[2]), (*theirs[0], *theirs[1], theirs[2]), strict=True):
        np.testing.assert_array_equal(a, b)


@compiled
def test_bad_arrays_are_refused_naming_the_argument() -> None:
    c = grid_transforms.compiled
    grid, dist, idx = np.ones((4, 5), bool), np.empty((4, 5)), np.empty((2, 4, 5), np.int32)
    with pytest.raises(TypeError, match="grid"):
        c.edt(grid.astype(np.int32), dist, idx[0], idx[1], 1.0, 1.0)
    with pytest.raises(TypeError, match="dist"):
        c.edt(grid, dist.astype(np.float32), idx[0], idx[1], 1.0, 1.0)
    with pytest.raises(ValueError, match="cols"):
        c.edt(grid, dist, idx[0], np.empty((5, 4), np.int32), 1.0, 1.0)
    with pytest.raises(TypeError, match="out"):
        c.label(grid, np.empty((4, 5), np.int64), False)
    with pytest.raises(ValueError, match="size"):
        c.dilate_rows(grid, np.empty((4, 5), bool), 0)
    with pytest.raises(ValueError, match="2-D"):
        grid_transforms.distance_transform_edt(np.ones(5, bool))


@compiled
def test_empty_fortran_and_read_only_grids_and_wide_windows_give_scipys_answers() -> None:
    rng = np.random.default_rng(6)
    fortran = np.asfortranarray(rng.random((23, 31)) > 0.2)
    frozen = rng.random((17, 19)) > 0.3
    frozen.setflags(write=False)
    for grid in (np.ones((0, 7), bool), np.ones((7, 0), bool), fortran, frozen):
        ref = ndimage.distance_transform_edt(grid, return_indices=True) if grid.size else None
        if ref is not None:
            for a, b in zip(grid_transforms.distance_transform_edt(grid, return_indices=True), ref, strict=True):
                np.testing.assert_array_equal(a, b)
        labels, n = grid_transforms.label(grid)
        ref_labels, ref_n = ndimage.label(grid)
        assert n == ref_n
        np.testing.assert_array_equal(labels, ref_labels)
    row = np.array([[0, 0, 1, 0, 0], [0, 0, 0, 0, 0]], bool)
    for size in (9, 10, 11, 1000):  # windows wider than the row: every cell of a row with a set cell is set
        ref = ndimage.maximum_filter1d(row.astype(np.uint8), size, axis=1, mode="constant", cval=0).astype(bool)
        np.testing.assert_array_equal(grid_transforms.dilate_rows(row, size), ref)


@pytest.mark.parametrize("sampling", [(0.5, 1.0, 2.0), 0.0, (-1.0, 1.0), float("nan"), ()])
def test_a_bad_sampling_is_refused(sampling) -> None:
    with pytest.raises(ValueError, match="sampling"):
        grid_transforms.distance_transform_edt(np.ones((3, 3), bool), sampling=sampling)
