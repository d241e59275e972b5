"""The mapping service: records drives to MCAP, maps them live and builds the final map, in worker threads."""

from __future__ import annotations

import asyncio
import logging
import re
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..component import Component, Core
from ..errors import MobikaError
from ..hardware.interfaces import TOPIC_DEPTH, TOPIC_ODOM, TOPIC_SCAN
from ..mapping.grid import OccupancyGrid
from ..mapping.map_io import save_map
from ..messages import DepthFrame, LaserScan, Odometry, Pose2D
from ..perception.virtual_scan import pointcloud_to_laserscan
from ..scopes import Scope
from ..store.db import utc_now
from ..store.files import private_dir
from .config import MappingConfig
from .recording_check import RecordingError, is_finished
from .retention import prune_recordings
from .se2 import between, compose

if TYPE_CHECKING:  # the pose-graph optimiser (scipy.optimize, sparse) loads only when a drive is mapped, the MCAP
    # library with the first recording or check of an interrupted one
    from .builder import BuildResult
    from .mcap_scan import ScanReport
    from .online import OnlineMapper
    from .recording import McapRecorder

log = logging.getLogger(__name__)
TOPIC_MAPPING = "mapping"
PRUNE_EVERY = 3600.0  # [s] between two passes of the recordings' retention
STOP_TIMEOUT = 5.0  # [s] for the recording to finish its file
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


def _online_mapper(cfg: Any) -> OnlineMapper:
    """A live mapper, its module (and the optimiser's) loaded in the calling worker thread, not on the loop."""
    from .online import OnlineMapper

    return OnlineMapper(cfg)


def _recorder(path: Path, flush_interval: float, flush_bytes: int) -> McapRecorder:
    """A recording's writer, the MCAP library loaded in the calling worker thread."""
    from .recording import McapRecorder

    return McapRecorder(path, flush_interval, flush_bytes)


def _scan(path: str) -> ScanReport:
    """What an interrupted recording holds, read in the calling worker thread; an MCAP error is a RecordingError
    with its message."""
    from mcap.exceptions import McapError

    from .mcap_scan import scan_file

    try:
        return scan_file(path)
    except McapError as err:
        raise RecordingError(str(err)) from err


class MappingBusy(MobikaError):
    """A mapping request that conflicts with what the service is doing (e.g. start while recording)."""


class RecordingExists(MappingBusy):
    """A recording of that name exists and the request did not ask to overwrite it."""


class MappingComponent(Component):
    """States: idle → recording (MCAP + live map) → building (offline pipeline) → idle with a built map."""

    name = "mapping"
    topics: ClassVar = {TOPIC_MAPPING: Scope.MAP_READ}

    def __init__(self, core: Core, cfg: MappingConfig) -> None:
        super().__init__(core, cfg)
        self.cfg: MappingConfig = cfg
        data = core.cfg.data_dir()
        self.recordings_dir = data / cfg.recordings_dir
        self.maps_dir = data / cfg.maps_dir
        self.state = "idle"
        self.recorder: McapRecorder | None = None
        self.online: OnlineMapper | None = None
        self.last_recording: dict[str, Any] | None = None
        self.build: dict[str, Any] = {"stage": None, "done": 0, "total": 0, "error": None, "result": None}
        self._live_png: tuple[int, bytes] | None = None
        self._odom_at_scan: Odometry | None = None  # the recording's newest odometry
        self._built: tuple[str, np.ndarray, np.ndarray] | None = None  # map name, last scan pose [map], its odom
        self._io = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mapping-io")
        self._cpu = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mapping-slam")
        self._pending: tuple[np.ndarray, LaserScan] | None = None
        self._wake = asyncio.Event()
        self._closing = False
        self.interrupted: dict[str, dict[str, Any]] = {}  # path -> what an unfinished recording found at start holds

    async def start(self) -> None:
        """Spawn the service's supervised jobs; all but the odometry tracker wait until there is something to do."""
        self._recording, self._stopping, self._stopped = asyncio.Event(), asyncio.Event(), asyncio.Event()
        self._builds: asyncio.Queue[dict[str, Any]] = asyncio.Queue()
        self.core.spawn("mapping.record", self._record_job)
        self.core.spawn("mapping.online", self._online_job)
        self.core.spawn("mapping.build", self._build_job)
        self.core.spawn("mapping.prune", self._prune_job)
        self._find_interrupted()
        if self.interrupted:
            self.core.spawn("mapping.inspect", self._inspect_job, restart=False)
        if self.cfg.record_to is not None:
            path = Path(self.cfg.record_to)
            await self.start_recording(path.stem, path, overwrite=self.cfg.record_overwrite)

    def _find_interrupted(self) -> None:
        """Recordings that do not end with the MCAP magic: a run killed while recording (checked cheaply here)."""
        paths = sorted(self.recordings_dir.glob("*.mcap")) if self.recordings_dir.is_dir() else []
        record_to = None if self.cfg.record_to is None else Path(self.cfg.record_to)
        if record_to is not None and record_to.is_file() and not self.cfg.record_overwrite:
            paths.append(record_to)
        for path in paths:
            try:
                finished = is_finished(path)
            except OSError as err:
                log.warning("recording %s cannot be read: %s", path, err.strerror or err)
                continue
            if not finished:
                self.interrupted[str(path)] = {"name": path.stem, "path": str(path), "state": "checking"}

    async def _inspect_job(self) -> None:
        """Read each interrupted recording up to its damage (in the I/O thread); log and publish what is usable."""
        loop = asyncio.get_running_loop()
        for key, entry in list(self.interrupted.items()):
            try:
                report = await loop.run_in_executor(self._io, _scan, entry["path"])
            except (OSError, RecordingError) as err:
                entry.update(state="unreadable", error=str(err))
                log.warning("interrupted recording %s cannot be read: %s", entry["path"], err)
            else:
                entry.update(state="interrupted", **report.as_dict())
                log.warning("%s; `mobika-server map build %s OUT.yaml` builds a map from the usable part",
                            report.sentence(), entry["path"])
            if key in self.interrupted:
                self.core.publish("events", {"kind": "recording_interrupted", "time": utc_now(), **entry})
        self._publish()

    async def _prune_job(self) -> None:
        """At start and then hourly: recordings past [mapping] recordings_keep_days or recordings_max_bytes go."""
        loop = asyncio.get_running_loop()
        while True:
            keep = {Path(p).resolve() for p, e in self.interrupted.items() if e["state"] == "checking"}
            if self.recorder is not None:
                keep.add(self.recorder.path.resolve())
            age, size = self.cfg.recordings_keep_days * 86400.0, self.cfg.recordings_max_bytes
            gone = await loop.run_in_executor(
                self._io, prune_recordings, self.recordings_dir, time.time(), age or None, size or None, keep
            )
            for path in gone:
                self.interrupted.pop(str(path), None)
                log.info("recording %s deleted (retention: [mapping] recordings_keep_days, recordings_max_bytes)",
                         path.name)
            await self.core.sleep(PRUNE_EVERY)

    # ---- recording -------------------------------------------------------------------------------

    async def start_recording(
        self, name: str | None = None, path: Path | None = None, overwrite: bool = False
    ) -> dict[str, Any]:
        """Record /scan, /odom, /virtual_scan to ``path`` (default recordings_dir/NAME.mcap) and map live; an
        existing file is :class:`RecordingExists` unless ``overwrite``."""
        if self.state != "idle":
            raise MappingBusy(f"mapping is {self.state}: wait or stop it first")
        stamp = datetime.fromtimestamp(self.core.epoch_now(), UTC).strftime("%Y%m%dT%H%M%SZ")
        name = name or f"drive-{stamp}"
        loop = asyncio.get_running_loop()
        if path is None:
            try:
                await loop.run_in_executor(self._io, private_dir, self.recordings_dir)
            except OSError as err:
                raise RecordingError(f"cannot create {self.recordings_dir}: {err.strerror or err}") from err
            path = self.recordings_dir / f"{name}.mcap"
        if path.exists() and not overwrite:
            raise RecordingExists(
                f"a recording {name!r} exists ({path}): choose another name or ask to overwrite it (overwrite: true)"
            )
        self.recorder = await loop.run_in_executor(
            self._io, _recorder, path, self.cfg.flush_interval, self.cfg.flush_bytes
        )
        self.interrupted.pop(str(path), None)
        self.online = await loop.run_in_executor(self._io, _online_mapper, self.cfg.slam)
        self.state = "recording"
        self.last_recording = {"name": name, "path": str(path), "started": self.core.now()}
        self._recording.set()
        self._publish()
        return self.status()

    async def stop_recording(self, build: bool = True) -> dict[str, Any]:
        """Finish the MCAP file; then build the map from it in the background (``build``)."""
        if self.state != "recording":
            raise MappingBusy(f"mapping is {self.state}, not recording")
        self._stopping.set()
        await asyncio.wait_for(self._stopped.wait(), STOP_TIMEOUT)
        self._stopped.clear()
        self.state = "idle"
        if build:
            self.state = "building"
            self.build = {"stage": "queued", "done": 0, "total": 0, "error": None, "result": None}
            self._builds.put_nowait(dict(self.last_recording))
        self._publish()
        return self.status()

    async def _record_job(self) -> None:
        """While recording: write every scan, odometry and depth frame (as a virtual scan) in order, feed scans
        to the live map; when asked to stop, finish the file."""
        loop = asyncio.get_running_loop()
        vcfg = self.core.cfg.costmap.virtual_scan
        while True:
            await self._recording.wait()
            subs = {t: self.core.subscribe(t, n) for t, n in ((TOPIC_SCAN, 64), (TOPIC_ODOM, 512), (TOPIC_DEPTH, 4))}
            getters = {t: asyncio.ensure_future(s.get()) for t, s in subs.items()}
            stop = asyncio.ensure_future(self._stopping.wait())
            try:
                while not self._stopping.is_set():
                    done, _ = await asyncio.wait([*getters.values(), stop], return_when=asyncio.FIRST_COMPLETED)
                    for topic, fut in list(getters.items()):
                        if fut in done:
                            getters[topic] = asyncio.ensure_future(subs[topic].get())
                            await self._write(loop, topic, fut.result(), vcfg)
            finally:
                for fut in (*getters.values(), stop):
                    fut.cancel()
                for sub in subs.values():
                    sub.close()
            rec, self.recorder = self.recorder, None
            if rec is not None:
                await loop.run_in_executor(self._io, rec.close)
                self.last_recording.update(
                    counts=dict(rec.counts), duration=round(self.core.now() - self.last_recording["started"], 3)
                )
            self._recording.clear()
            self._stopping.clear()
            self._stopped.set()

    async def _write(self, loop: asyncio.AbstractEventLoop, topic: str, msg: Any, vcfg: Any) -> None:
        rec = self.recorder
        if rec is None:
            return
        if topic == TOPIC_ODOM:
            self._odom_at_scan = msg
            await loop.run_in_executor(self._io, rec.odometry, msg)
        elif topic == TOPIC_SCAN:
            await loop.run_in_executor(self._io, rec.scan, msg)
            if self._odom_at_scan is not None:
                self._pending = (np.array(self._odom_at_scan.pose.as_tuple()), msg)
                self._wake.set()
        elif isinstance(msg, DepthFrame):
            def virtual() -> None:
                rec.virtual_scan(pointcloud_to_laserscan(msg.to_point_cloud().points, vcfg, msg.stamp))

            await loop.run_in_executor(self._io, virtual)

    async def _online_job(self) -> None:
        """Match the newest scan whenever the worker is free; publish progress at most live_rate times a second."""
        loop = asyncio.get_running_loop()
        last_pub = 0.0
        while True:
            await self._wake.wait()
            self._wake.clear()
            pending, self._pending = self._pending, None
            if pending is None or self.online is None:
                continue
            await loop.run_in_executor(self._cpu, self.online.update, *pending)
            now = time.monotonic()
            if now - last_pub >= 1.0 / self.cfg.live_rate:
                last_pub = now
                self._publish()

    # ---- building --------------------------------------------------------------------------------

    async def _build_job(self) -> None:
        """Build each queued recording in a worker thread; the map goes to maps_dir under the recording's name."""
        while True:
            rec = await self._builds.get()
            await self._build(rec)

    async def _build(self, rec: dict[str, Any]) -> None:
        loop = asyncio.get_running_loop()
        name = rec["name"]
        self.build = {"stage": "reading", "done": 0, "total": 0, "error": None, "result": None}

        def progress(stage: str, done: int, total: int) -> None:
            if self._closing:  # the server stops: end the worker thread now, not after the whole build
                raise MappingBusy("the server is stopping")
            self.build.update(stage=stage, done=done, total=total)

        def work() -> tuple[BuildResult, np.ndarray]:
            from .builder import build_map
            from .recording import read_recording

            recording = read_recording(rec["path"])
            result = build_map(recording.odometry, recording.scans, self.cfg.slam, progress)
            try:
                private_dir(self.maps_dir)
            except OSError as err:
                raise RecordingError(f"cannot create {self.maps_dir}: {err.strerror or err}") from err
            save_map(result.grid, self.maps_dir / f"{name}.yaml")
            return result, recording.odometry[-1]

        try:
            result, last_odom = await loop.run_in_executor(self._cpu, work)
            self._built = (name, result.trajectory[-1], last_odom)
            self.build.update(stage="done", result={
                "map": name, "scans": result.stats.scans, "keyframes": result.stats.keyframes,
                "loop_closures": result.loop_edges, "seconds": round(result.seconds, 2),
            })
        except MobikaError as err:
            self.build.update(stage="failed", error=str(err))
        finally:
            self.state = "idle"
            self._publish()

    # ---- queries ---------------------------------------------------------------------------------

    def maps(self) -> list[str]:
        return sorted(p.stem for p in self.maps_dir.glob("*.yaml") if not p.stem.endswith(".keepout"))

    def map_path(self, name: str) -> Path:
        if not NAME_RE.match(name) or not (self.maps_dir / f"{name}.yaml").is_file():
            raise KeyError(name)
        return self.maps_dir / f"{name}.yaml"

    def pose_in(self, name: str) -> Pose2D | None:
        """Where the robot is now in a map built from this run's recording: its last scan pose moved on by the
        odometry since (None for other maps)."""
        odom = self.core.odometry()
        if self._built is None or self._built[0] != name or odom is None:
            return None
        _, last_pose, last_odom = self._built
        p = compose(last_pose, between(last_odom, np.array(odom.pose.as_tuple())))
        return Pose2D(float(p[0]), float(p[1]), float(p[2]))

    def live_grid(self) -> tuple[int, OccupancyGrid] | None:
        online = self.online
        if online is None:
            return None
        grid, version = online.grid(), online.status().version
        return None if grid is None else (version, grid)

    def status(self) -> dict[str, Any]:
        online = None
        if self.online is not None:
            st = self.online.status()
            online = {"scans": st.scans, "keyframes": st.keyframes, "loop_closures": st.loop_closures,
                      "pose": {"x": st.pose[0], "y": st.pose[1], "theta": st.pose[2]}, "version": st.version}
        rec = None
        if self.last_recording is not None:
            rec = {k: v for k, v in self.last_recording.items() if k != "started"}
            if self.recorder is not None:
                rec.update(counts=dict(self.recorder.counts), duration=self.core.now() - self.last_recording["started"])
        return {"state": self.state, "recording": rec, "online": online, "build": dict(self.build), "maps": self.maps(),
                "interrupted": [dict(e) for e in self.interrupted.values()]}

    def _publish(self) -> None:
        self.core.publish(TOPIC_MAPPING, self.status())

    async def close(self) -> None:
        self._closing = True
        if self.state == "recording":
            await self.stop_recording(build=False)
        self._io.shutdown(wait=False, cancel_futures=True)
        self._cpu.shutdown(wait=False, cancel_futures=True)
