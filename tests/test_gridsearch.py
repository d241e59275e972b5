"""The compiled grid searches (_gridsearch.c): built where CI runs, the wavefront's lengths bit for bit scipy's, the
shortcuts exactly the numpy smoother's."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from mobika_server.mapping.costmap_grid import Costmap
from mobika_server.planning import compiled, sight, smoothing, wavefront

FALLBACK_ENV = "MOBIKA_GRIDSEARCH_FALLBACK"  # set to 1 where running without the extension is intended


@pytest.mark.skipif(os.environ.get(FALLBACK_ENV) == "1", reason=f"{FALLBACK_ENV}=1: the numpy fallback is intended")
def test_the_extension_is_built() -> None:
    assert compiled.gridsearch is not None, "pip install -e . built no _gridsearch: is a C compiler installed?"


def random_case(rng: np.random.Generator, with_known: bool):
    """A random box of the free mask, Ω a random part of it, a source, and a previous pass's final cells."""
    h, w = (int(v) for v in rng.integers(1, 60, size=2))
    free = rng.random((h + 4, w + 4)) > rng.uniform(0.0, 0.4)
    box = (2, h + 2, 2, w + 2)
    inside = rng.random((h, w)) > rng.uniform(0.0, 0.2)
    source = (int(rng.integers(2, h + 2)), int(rng.integers(2, w + 2)))
    known = None
    if with_known:
        rr, cc = np.mgrid[0:h, 0:w]
        mask = np.hypot(rr - (source[0] - 2), cc - (source[1] - 2)) <= rng.uniform(0.0, 20.0)
        mask &= rng.random((h, w)) > 0.1
        lengths = np.where(mask, np.hypot(rr - (source[0] - 2), cc - (source[1] - 2)) * rng.uniform(1.0, 1.2), np.inf)
        known = (mask, lengths)
    return free, box, inside, source, float(rng.uniform(0.0, 80.0)), known


@pytest.mark.skipif(compiled.gridsearch is None, reason="the _gridsearch extension is not built")
@pytest.mark.parametrize("with_known", [False, True], ids=["from-source", "from-known"])
@pytest.mark.parametrize("steps", ["octile", "unit"])
def test_bounded_dijkstra_gives_exactly_the_scipy_wavefronts_lengths(steps: str, with_known: bool) -> None:
    rng = np.random.default_rng(11 + with_known)
    step_lengths = wavefront._LENGTHS if steps == "octile" else wavefront._UNIT
    for _ in range(60):
        args = random_case(rng, with_known)
        ours = wavefront._distances(*args, step_lengths)
        ref = wavefront._scipy_distances(*args, step_lengths)
        assert ours.shape == ref.shape and ours.dtype == np.float64
        np.testing.assert_array_equal(ours, ref)


def test_the_fallback_runs_scipy(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(compiled, "gridsearch", None)
    runs = []
    scipy_distances = wavefront._scipy_distances
    monkeypatch.setattr(wavefront, "_scipy_distances", lambda *a: runs.append(a) or scipy_distances(*a))
    free = np.ones((30, 30), dtype=bool)
    lengths = wavefront.path_lengths(free, (5, 5), np.array([5, 20]), np.array([25, 25]), 100.0, 2.0).lengths
    assert runs and lengths == pytest.approx([20.0, 5.0 + 15.0 * math.sqrt(2.0)])


@pytest.mark.skipif(compiled.gridsearch is None, reason="the _gridsearch extension is not built")
def test_bad_arrays_are_refused_naming_the_argument() -> None:
    gs = compiled.gridsearch
    costs, ok, out = np.ones((4, 5)), np.ones((4, 5), dtype=bool), np.empty((4, 5))
    seeds, lengths = np.zeros(1, dtype=np.int64), np.zeros(1)
    with pytest.raises(TypeError, match="costs"):
        gs.astar(costs.astype(np.float32), (0, 0), (3, 4), 1.0)
    with pytest.raises(TypeError, match="costs"):
        gs.astar(np.asfortranarray(np.ones((4, 5))), (0, 0), (3, 4), 1.0)
    with pytest.raises(ValueError, match="costs"):
        gs.astar(np.ones(20), (0, 0), (3, 4), 1.0)
    with pytest.raises(ValueError, match="start and goal"):
        gs.astar(costs, (0, 0), (4, 4), 1.0)
    with pytest.raises(ValueError, match="delta"):
        gs.astar(costs, (0, 0), (3, 4), 0.0)
    with pytest.raises(TypeError, match="ok"):
        gs.dijkstra(ok.astype(np.int32), out, seeds, lengths, 1.0, 1.5, 9.0)
    with pytest.raises(TypeError, match="out"):
        gs.dijkstra(ok, out.copy(order="F")[:, ::2], seeds, lengths, 1.0, 1.5, 9.0)
    out.flags.writeable = False
    with pytest.raises(TypeError, match="out"):
        gs.dijkstra(ok, out, seeds, lengths, 1.0, 1.5, 9.0)
    out = np.empty((4, 5))
    with pytest.raises(ValueError, match="out"):
        gs.dijkstra(ok, np.empty((5, 4)), seeds, lengths, 1.0, 1.5, 9.0)
    with pytest.raises(TypeError, match="seeds"):
        gs.dijkstra(ok, out, seeds.astype(np.int32), lengths, 1.0, 1.5, 9.0)
    with pytest.raises(ValueError, match="seeds"):
        gs.dijkstra(ok, out, np.array([20]), lengths, 1.0, 1.5, 9.0)
    with pytest.raises(ValueError, match="lengths"):
        gs.dijkstra(ok, out, seeds, np.zeros(2), 1.0, 1.5, 9.0)
    with pytest.raises(ValueError, match="lengths"):
        gs.dijkstra(ok, out, seeds, np.array([-1.0]), 1.0, 1.5, 9.0)
    with pytest.raises(ValueError, match="limit"):
        gs.dijkstra(ok, out, seeds, lengths, 1.0, 1.5, math.inf)
    with pytest.raises(ValueError, match="step lengths"):
        gs.dijkstra(ok, out, seeds, lengths, 0.0, 1.5, 9.0)
    gs.dijkstra(ok, out, seeds, lengths, 1.0, 1.5, 2.0)
    assert out[0, :4].tolist() == [0.0, 1.0, 2.0, math.inf] and out[1, 1] == 1.5


@pytest.mark.skipif(compiled.gridsearch is None, reason="the _gridsearch extension is not built")
@pytest.mark.parametrize("with_feet", [False, True], ids=["no-feet", "feet"])
def test_compiled_ray_cast_gives_exactly_the_numpy_casts_answers(with_feet: bool) -> None:
    rng = np.random.default_rng(21 + with_feet)
    for _ in range(200):
        h, w = (int(v) for v in rng.integers(1, 50, size=2))
        window = rng.random((h, w)) < rng.uniform(0.0, 0.3)
        corner = (int(rng.integers(0, 100)), int(rng.integers(0, 100)))
        n = int(rng.integers(1, 40))
        rows = rng.integers(corner[0] - 5, corner[0] + h + 5, size=n).astype(np.int64)
        cols = rng.integers(corner[1] - 5, corner[1] + w + 5, size=n).astype(np.int64)
        cr, cc = corner[0] + rng.uniform(0.0, h), corner[1] + rng.uniform(0.0, w)
        dr, dc = cr - rows, cc - cols
        length = np.hypot(dr, dc)
        u = np.linspace(0.0, 1.0, math.ceil(float(length.max()) * 4.0) + 1)[None, :]
        feet = (cr + rng.uniform(-5, 5), cc + rng.uniform(-5, 5), float(rng.uniform(0.0, 4.0))) if with_feet else (
            0.0, 0.0, -1.0)
        ignore = float(rng.uniform(0.0, 8.0))
        ours = np.empty(n, dtype=bool)
        compiled.gridsearch.cast(window, rows, cols, length, u[0], ours, corner, (cr, cc), ignore, feet)
        np.testing.assert_array_equal(ours, sight._cast(window, rows, cols, dr, dc, length, u, corner, ignore, feet))


@pytest.mark.skipif(compiled.gridsearch is None, reason="the _gridsearch extension is not built")
def test_compiled_ellipse_spans_give_exactly_the_numpy_region(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(31)
    cases = []
    for _ in range(200):
        shape = (int(rng.integers(1, 120)), int(rng.integers(1, 120)))
        source = (int(rng.integers(0, shape[0])), int(rng.integers(0, shape[1])))
        k = int(rng.integers(1, 4))
        centers = np.column_stack((rng.uniform(-10, shape[0] + 10, k), rng.uniform(-10, shape[1] + 10, k)))
        reach = rng.uniform(0.0, 150.0, k)
        cases.append((shape, source, centers, reach))
    ours = [wavefront._region(*case) for case in cases]
    monkeypatch.setattr(compiled, "gridsearch", None)
    for (box, inside), case in zip(ours, cases):
        ref_box, ref_inside = wavefront._region(*case)
        assert box == ref_box
        np.testing.assert_array_equal(inside, ref_inside)


def random_path(rng: np.random.Generator) -> tuple[Costmap, np.ndarray, np.ndarray]:
    """A random grid of costs (some inf) and a path on it: a walk of cell centres with loose ends, or scattered points
    partly off the grid (segments through blocked and off-grid cells, repeated points, runs of over 128 pieces)."""
    h, w = (int(v) for v in rng.integers(3, 200, size=2))
    res, origin = float(rng.choice([0.025, 0.05, 0.0731])), (float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)))
    if rng.random() < 0.5:
        costs = rng.choice([1.0, 1.5, 2.0, 3.7, np.inf], size=(h, w), p=[0.5, 0.2, 0.1, 0.1, 0.1])
    else:
        costs = np.where(rng.random((h, w)) < 0.05, np.inf, 1.0 + 2.0 * rng.random((h, w)))
    n = int(rng.integers(3, 150))
    if rng.random() < 0.8:
        cells = np.cumsum(rng.integers(-1, 2, size=(n, 2)), axis=0) + (rng.integers(0, w), rng.integers(0, h))
        points = origin + (cells + 0.5) * res
        points[[0, -1]] += rng.uniform(-res, res, size=(2, 2))
    else:
        points = origin + rng.uniform(-2, max(h, w) + 2, size=(n, 2)) * res
    return Costmap(np.zeros((h, w), np.uint8), res, origin), costs, points


@pytest.mark.skipif(compiled.gridsearch is None, reason="the _gridsearch extension is not built")
def test_compiled_shortcuts_keep_exactly_the_numpy_smoothers_points(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(41)
    cases = [random_path(rng) for _ in range(400)]
    ours = [smoothing.shortcut(*case) for case in cases]
    monkeypatch.setattr(compiled, "gridsearch", None)
    for kept, case in zip(ours, cases):
        np.testing.assert_array_equal(kept, smoothing.shortcut(*case))
    assert sum(len(kept) < len(case[2]) for kept, case in zip(ours, cases)) > 300  # most paths were shortcut


@pytest.mark.skipif(compiled.gridsearch is None, reason="the _gridsearch extension is not built")
def test_bad_shortcut_arguments_are_refused() -> None:
    costs, points = np.ones((4, 5)), np.array([[0.5, 0.5], [1.5, 0.5], [2.5, 0.5]])
    seg, _ = smoothing.segment_costs(Costmap(np.zeros((4, 5), np.uint8), 1.0), costs, points[:-1], points[1:])
    prefix = np.array([0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="points"):
        compiled.gridsearch.shortcut(costs, np.zeros((3, 3)), seg, seg, prefix, (0.0, 0.0), 1.0)
    with pytest.raises(ValueError, match="prefix"):
        compiled.gridsearch.shortcut(costs, points, seg, seg, np.zeros(2), (0.0, 0.0), 1.0)
    with pytest.raises(TypeError, match="seg_int"):
        compiled.gridsearch.shortcut(costs, points, seg, seg.astype(np.float32), prefix, (0.0, 0.0), 1.0)
    with pytest.raises(ValueError, match="res"):
        compiled.gridsearch.shortcut(costs, points, seg, seg, prefix, (0.0, 0.0), 0.0)
    kept = np.frombuffer(compiled.gridsearch.shortcut(costs, points, seg, seg, prefix, (0.0, 0.0), 1.0), np.int64)
    assert kept.tolist() == [0, 2]  # the straight line: no costlier, no longer
