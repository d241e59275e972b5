"""The compiled grid searches (_gridsearch.c): built where CI runs, refusing arrays they cannot read."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from mobika_server.planning import compiled

FALLBACK_ENV = "MOBIKA_GRIDSEARCH_FALLBACK"  # set to 1 where running without the extension is intended


@pytest.mark.skipif(os.environ.get(FALLBACK_ENV) == "1", reason=f"{FALLBACK_ENV}=1: the numpy fallback is intended")
def test_the_extension_is_built() -> None:
    assert compiled.gridsearch is not None, "pip install -e . built no _gridsearch: is a C compiler installed?"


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
    gs.dijkstra(ok, out, seeds, lengths, 1.0, 1.5, 2.0)
    assert out[0, :4].tolist() == [0.0, 1.0, 2.0, math.inf] and out[1, 1] == 1.5
