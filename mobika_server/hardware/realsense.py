"""Intel RealSense depth camera (optional extra ``[realsense]``): the same DepthFrame messages as the simulator."""

from __future__ import annotations

import asyncio
import importlib
from typing import Any

import numpy as np

from ..clock import Clock
from ..errors import DeviceError
from ..messages import CameraIntrinsics, DepthFrame
from .interfaces import TOPIC_DEPTH, DepthCameraDevice, Publish

MAX_WIDTH = 160  # [px] frames are decimated to at most this width: the virtual scan needs no more


def require_pyrealsense2() -> Any:
    """Import pyrealsense2 or raise a DeviceError that says how to install it."""
    try:
        return importlib.import_module("pyrealsense2")
    except ImportError as err:
        raise DeviceError(
            "[camera] backend = 'realsense' needs pyrealsense2: pip install 'mobika-server[realsense]' "
            "(or set [camera] backend = 'none')"
        ) from err


def decimate(depth: np.ndarray, k: CameraIntrinsics, step: int) -> tuple[np.ndarray, CameraIntrinsics]:
    """Every ``step``-th pixel and the matching intrinsics (pixel centres kept consistent)."""
    if step <= 1:
        return depth, k
    small = depth[step // 2 :: step, step // 2 :: step]
    h, w = small.shape
    cx = (k.cx - step // 2) / step
    cy = (k.cy - step // 2) / step
    return small, CameraIntrinsics(w, h, k.fx / step, k.fy / step, cx, cy)


class RealsenseCamera(DepthCameraDevice):
    """Streams z16 depth at ``[camera] width × height @ rate``; frames wait in a worker thread, not the loop."""

    def __init__(self, publish: Publish, cfg: Any, clock: Clock) -> None:
        super().__init__(publish)
        self.cfg, self.clock = cfg, clock
        self.mount = cfg.mount.pose()
        self._pipeline: Any = None

    async def run(self) -> None:
        rs = require_pyrealsense2()
        self.status = "connecting"
        try:
            try:
                cameras = len(await asyncio.to_thread(lambda: rs.context().query_devices()))
            except RuntimeError as err:
                raise DeviceError(f"realsense: cannot start the depth stream: {err}") from err
            if cameras == 0:  # pipeline.start would wait ~15 s for a camera to appear, then fail the same way
                raise DeviceError("realsense: cannot start the depth stream: no RealSense camera is connected")
            pipeline = rs.pipeline()
            config = rs.config()
            config.enable_stream(rs.stream.depth, self.cfg.width, self.cfg.height, rs.format.z16, int(self.cfg.rate))
            try:
                profile = await asyncio.to_thread(pipeline.start, config)
            except RuntimeError as err:
                raise DeviceError(f"realsense: cannot start the depth stream: {err}") from err
            self._pipeline = pipeline
            scale = profile.get_device().first_depth_sensor().get_depth_scale()
            i = profile.get_stream(rs.stream.depth).as_video_stream_profile().get_intrinsics()
            k = CameraIntrinsics(i.width, i.height, i.fx, i.fy, i.ppx, i.ppy)
            step = max(1, -(-i.width // MAX_WIDTH))
            self.status = "ok"
            while True:
                try:
                    frames = await asyncio.to_thread(pipeline.wait_for_frames, 2000)
                except RuntimeError as err:
                    raise DeviceError(f"realsense: no frame within 2 s: {err}") from err
                raw = np.asanyarray(frames.get_depth_frame().get_data())
                depth = raw.astype(np.float32) * np.float32(scale)
                depth[depth > self.cfg.range_max] = 0.0
                small, kk = decimate(depth, k, step)
                self.publish(TOPIC_DEPTH, DepthFrame(self.clock.now(), np.ascontiguousarray(small), kk, self.mount))
        finally:
            await self.close()

    async def close(self) -> None:
        pipeline, self._pipeline = self._pipeline, None
        if pipeline is not None:
            try:
                await asyncio.to_thread(pipeline.stop)
            except RuntimeError:
                pass
        await super().close()
