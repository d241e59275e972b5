"""The loop search's local maps are shared by neighbouring candidates, survive a rigid move of their window (an
optimisation that shifts the whole corridor) and are rebuilt when the window's own shape changed."""

from __future__ import annotations

import numpy as np

from mobika_server.slam.config import LOOP_MATCHER
from mobika_server.slam.loop_maps import LoopMaps
from mobika_server.slam.se2 import compose


def _keyframes(n: int = 60) -> tuple[np.ndarray, list[np.ndarray]]:
    """Keyframes every 0.2 m along a corridor 2 m wide (x axis), each seeing both walls 3 m ahead and behind."""
    poses = np.column_stack((0.2 * np.arange(n), np.zeros(n), np.zeros(n)))
    s = np.arange(-3.0, 3.0, 0.1)
    cloud = np.vstack([np.column_stack((s, np.full_like(s, y))) for y in (-1.0, 1.0)])
    return poses, [cloud.copy() for _ in range(n)]


def test_neighbouring_candidates_share_one_map() -> None:
    poses, clouds = _keyframes()
    maps = LoopMaps(0.05, LOOP_MATCHER, stride=4)
    windows = {maps.window(55, j, 10) for j in (19, 20, 21)}
    assert windows == {(10, 31)}
    first = maps.get(poses, clouds, 10, 31)
    assert maps.get(poses, clouds, 10, 31) is first and maps.built == 1
    assert np.allclose(first.shape[0], 0.0) and np.allclose(first.shape[-1], [4.0, 0.0, 0.0])


def test_a_rigid_move_keeps_the_map_a_bent_window_rebuilds_it() -> None:
    poses, clouds = _keyframes()
    maps = LoopMaps(0.05, LOOP_MATCHER, stride=4, tolerance=0.01)
    first = maps.get(poses, clouds, 10, 31)
    moved = compose(np.array([1.5, -0.4, 0.3]), poses)  # the whole graph shifted and turned
    assert maps.get(moved, clouds, 10, 31) is first
    bent = moved.copy()
    bent[30] = compose(bent[30], np.array([0.03, 0.0, 0.0]))  # one keyframe of the window 3 cm further on
    rebuilt = maps.get(bent, clouds, 10, 31)
    assert rebuilt is not first and maps.built == 2
    assert np.allclose(rebuilt.shape[20], [4.03, 0.0, 0.0])


def test_only_the_last_used_maps_are_kept() -> None:
    poses, clouds = _keyframes()
    maps = LoopMaps(0.05, LOOP_MATCHER, keep=2)
    a = maps.get(poses, clouds, 0, 11)
    maps.get(poses, clouds, 4, 15)
    assert maps.get(poses, clouds, 0, 11) is a  # used again: kept
    maps.get(poses, clouds, 8, 19)  # evicts (4, 15), the least recently used
    assert maps.get(poses, clouds, 0, 11) is a and maps.built == 3
    maps.get(poses, clouds, 4, 15)
    assert maps.built == 4


def test_the_maps_kept_fit_the_memory_budget() -> None:
    poses, clouds = _keyframes()
    one = LoopMaps(0.05, LOOP_MATCHER).get(poses, clouds, 0, 11).nbytes
    maps = LoopMaps(0.05, LOOP_MATCHER, keep=12, budget=2 * one + one // 2)
    a = maps.get(poses, clouds, 0, 11)
    maps.get(poses, clouds, 1, 12)
    maps.get(poses, clouds, 2, 13)  # a third map of the same size is over the budget: the oldest goes
    assert maps.get(poses, clouds, 0, 11) is not a and maps.built == 4
