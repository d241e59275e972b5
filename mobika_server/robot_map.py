"""The robot's map and named places: the active map, switching to another, the places staff name on it."""

from __future__ import annotations

import asyncio
import os
from pathlib import Path
from typing import Any

from .errors import InvalidRequest
from .geometry import wrap_angle
from .localization.ekf import EkfLocalizer
from .localization.service import CorrectionService, RelocalizationService
from .mapping.active import save_active
from .mapping.grid import OccupancyGrid
from .mapping.map_io import load_map
from .mapping.png import render_map_png
from .messages import Pose2D
from .navigation.perception import CostmapUpdater
from .navigation.service import NavigationService
from .store import labels as location_labels
from .store.db import utc_now
from .tasks.model import Reason


class MapCommands:
    """Mixed into :class:`~mobika_server.runtime.Robot`: the map it navigates on and the places named on it."""

    def map_png(self) -> bytes:
        """The map rendered as a PNG, once."""
        if self._map_png is None:
            self._map_png = render_map_png(self.grid)
        return self._map_png

    def map_identity(self) -> dict[str, str]:
        """The active map's name and the building level it covers (GET /status ``map``, for fleet managers); worked
        out once per active map (resolving the paths asks the file system, and every status asks for it)."""
        cached = self._map_identity
        if cached is None or cached[0] != self.map_path:
            configured = self.cfg.resolve(self.cfg.map.file)
            on_configured = Path(self.map_path).resolve() == configured.resolve()
            name = self.cfg.map.name if on_configured and self.cfg.map.name else Path(self.map_path).stem
            cached = self._map_identity = (self.map_path, {"name": name, "level": self.cfg.map.level})
        return dict(cached[1])

    async def activate_map(self, path: str | os.PathLike[str], pose: Pose2D) -> None:
        """Make the map at ``path`` the active one (e.g. one just built): tasks end, the grid, the localization
        (restarted at ``pose`` [new map]), the costmap (with the map's stored keep-out mask) and the
        planner are replaced. Recorded in data_dir (active_map.json): the next start comes up on it."""
        grid = await asyncio.to_thread(load_map, path)
        localization = await asyncio.to_thread(EkfLocalizer, grid, self.cfg.localization, pose)
        relocalization = await asyncio.to_thread(RelocalizationService, localization, grid)
        costmap = await self._costmap_for(path, grid)
        configured = self.cfg.resolve(self.cfg.map.file)
        await asyncio.to_thread(save_active, self.cfg.data_dir(), Path(path), configured)
        self.map_state = {"configured": str(configured), "activated": {"map": str(Path(path).resolve()),
                          "at": utc_now()}, "fallback": None}
        self.tasks.cancel_all(Reason.CANCELED)
        old_nav, c = self.nav, self.cfg
        self.grid, self.localization, self.costmap, self.map_path = grid, localization, costmap, Path(path)
        self.relocalization = relocalization
        self.correction = CorrectionService(localization)
        self.nav = NavigationService(grid, c.robot.radius, costmap, c.navigation, c.planner, c.controller)
        self.persons.grid = grid
        self._map_png = None
        self.set_pose(pose)
        old_nav.close()

    async def _costmap_for(self, path: str | os.PathLike[str], grid: OccupancyGrid) -> CostmapUpdater:
        """The costmap of a map, with its stored keep-out mask (if any)."""
        from .mapping.keepout import load_keepout

        costmap = await asyncio.to_thread(CostmapUpdater, grid, self.cfg.robot.radius, self.cfg.costmap)
        _, mask = await asyncio.to_thread(load_keepout, path, grid, self.cfg.data_dir())
        if mask is not None:
            await asyncio.to_thread(costmap.costmap.set_keepout, mask)
        return costmap

    def check_on_map(self, x: float, y: float, field: str) -> None:
        """Raise InvalidRequest (422) unless (x, y) [m] lies on the map."""
        if not self.grid.contains(x, y):
            x0, y0, x1, y1 = self.grid.extent()
            raise InvalidRequest(f"{field}.x/y", f"({x}, {y}) m is outside the map [{x0}, {x1}] × [{y0}, {y1}] m")

    def locations_view(self) -> dict[str, dict[str, Any]]:
        return {
            name: {"x": p.x, "y": p.y, "theta": p.theta, "updated_at": at, "labels": self.location_labels.get(name, {})}
            for name, (p, at) in self.locations.items()
        }

    async def put_location(
        self, name: str, x: float, y: float, theta: float, labels: dict[str, str] | None = None
    ) -> None:
        """Create or replace a location; ``labels`` (display names per language) replace its labels, None keeps them."""
        pose = Pose2D(x, y, wrap_angle(theta))
        at = await self.store.put_location(name, pose)
        self.locations[name] = (pose, at)
        if labels is not None:
            await self.store.call(location_labels.write, name, labels)
            self.location_labels[name] = dict(labels)
            if not labels:
                self.location_labels.pop(name, None)

    async def delete_location(self, name: str) -> bool:
        existed = await self.store.delete_location(name)
        await self.store.call(location_labels.write, name, {})
        self.locations.pop(name, None)
        self.location_labels.pop(name, None)
        return existed
