"""Graph SLAM with its loop search in a worker process beside the front end, speculating, with the sequential result."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..messages import LaserScan
from .config import SlamConfig
from .loop_closure import LoopSearch, candidates
from .loop_worker import LoopWorker
from .mapper import GraphSlam


@dataclass(frozen=True, slots=True)
class _Mark:
    """The mapper's state right after a search was started at keyframe k (before that keyframe's submap rebuild)."""

    k: int
    lengths: tuple[int, int, int, int, int, int]  # nodes, edges, clouds, travel, scan_keyframe, scan_offset
    front_end: tuple  # matcher, icp, last odom, last matched, pose, travel
    counts: tuple[int, ...]  # stats: scans, matched, filtered, retries, retried, keyframes


class _Rewind(Exception):
    """The search in flight optimises the graph: what the front end did since is redone from its keyframe."""


class PipelinedSlam(GraphSlam):
    """:class:`GraphSlam` whose loop search of keyframe k runs in a worker process (:mod:`.loop_worker`) while the
    front end goes on, up to the next keyframe that searches or the scan at which the worker has answered; its
    closures are then added where the sequential mapper adds them. When they optimise the graph (one search in
    nine on Freiburg 079), the scans matched since keyframe k are undone and matched again on the optimised
    poses: the same input gives the same map as :class:`GraphSlam`, bit for bit, however the two processes are
    scheduled. :meth:`finish` waits for the last search; :meth:`close` ends the worker."""

    def __init__(self, cfg: SlamConfig | None = None, start: np.ndarray | None = None) -> None:
        super().__init__(cfg, start)
        self._worker = LoopWorker(self.cfg)
        self._sent = 0  # keyframe clouds the worker has
        self._inflight: _Mark | None = None  # the search the worker runs
        self._since: list[tuple[np.ndarray, LaserScan]] = []  # updates since the search in flight began
        self._search: LoopSearch | None = None  # its answer, once in
        self.rewinds = 0

    def update(self, odom: np.ndarray, scan: LaserScan) -> np.ndarray:
        if self._inflight is not None and self._worker.ready():  # sooner applied, less to redo; the same map
            try:
                self._resolve()
            except _Rewind:
                self._rewind()
        if self._inflight is not None:
            self._since.append((odom, scan))
        try:
            return super().update(odom, scan)
        except _Rewind:
            return self._rewind()

    def finish(self) -> None:
        """Wait for the search in flight and apply it (redoing the scans after it if it optimises)."""
        while self._inflight is not None:
            try:
                self._resolve()
            except _Rewind:
                self._rewind()

    def close(self) -> None:
        self._worker.close()

    def _add_keyframe(self, cloud: np.ndarray, rel: np.ndarray | None, info: np.ndarray | None = None) -> None:
        if self._inflight is not None and self.cfg.loop_closure and len(self.graph.nodes) % self.cfg.loop_every == 0:
            self._resolve()
        super()._add_keyframe(cloud, rel, info)

    def _search_loops(self, k: int) -> None:
        g, st = self.graph, self.stats
        poses, travel = np.array(g.nodes), np.array(self.travel)
        if not self._sent and not candidates(poses, travel, k, self.cfg):
            self._count(LoopSearch([], 0, 0))  # nothing to try yet, nothing pending: while the worker starts up
            return
        mark = _Mark(
            k, (len(g.nodes), len(g.edges), len(self.clouds), len(self.travel), len(self.scan_keyframe),
                len(self.scan_offset)),
            (self._matcher, self._icp, self._last_odom, self._matched, self._pose, self._travel),
            (st.scans, st.matched, st.filtered, st.retries, st.retried, st.keyframes),
        )
        self._worker.submit(k, poses, travel, self.clouds[self._sent:])
        self._sent = len(self.clouds)
        self._inflight, self._since = mark, []

    def _resolve(self) -> None:
        """Apply the search in flight: its closures' edges where the sequential mapper put them; raises
        :class:`_Rewind` (state untouched) if they optimise the graph."""
        mark = self._inflight
        search = self._search = self._worker.result()
        new = self._closure_edges(search)
        if new and self._needs_optimising(mark.k, new):
            raise _Rewind
        self._inflight = None
        self._count(search)
        self.graph.edges[mark.lengths[1]:mark.lengths[1]] = new
        self._since = []

    def _rewind(self) -> np.ndarray:
        """Back to the in-flight search's keyframe, its closures added and optimised, then the scans since again."""
        mark, search = self._inflight, self._search
        self._inflight, since = None, self._since
        self._since = []
        self.rewinds += 1
        g = self.graph
        n_nodes, n_edges, n_clouds, n_travel, n_kf, n_off = mark.lengths
        del g.nodes[n_nodes:], g.edges[n_edges:], self.clouds[n_clouds:], self.travel[n_travel:]
        del self.scan_keyframe[n_kf:], self.scan_offset[n_off:]
        self._matcher, self._icp, self._last_odom, self._matched, self._pose, self._travel = mark.front_end
        st = self.stats
        st.scans, st.matched, st.filtered, st.retries, st.retried, st.keyframes = mark.counts
        self._apply_closures(mark.k, search)
        if mark.k % self.cfg.submap_every == 0 or self._matcher is None:
            self._rebuild_submap()
        pose = self.pose
        for odom, scan in since:
            pose = self.update(odom, scan)
        return pose
