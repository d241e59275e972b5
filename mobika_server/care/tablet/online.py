"""The kiosks' presence for the tablet component: the WebSocket's hooks, the 'tablet offline' alert, reminders seen."""

from __future__ import annotations

import logging
from typing import Any

from ...errors import MobikaError
from ...wording.say import At, say
from ..reminders.store import iso
from .presence import Presence

log = logging.getLogger(__name__)
OFFLINE_KEY = "tablet_offline"  # the dedupe key of the 'tablet offline' alert
WATCH_PERIOD = 1.0  # [s]


class KioskPresence:
    """Mixed into :class:`~mobika_server.care.tablet.component.TabletComponent`."""

    core: Any
    cfg: Any
    presence: Presence
    _alerted: bool | None  # the 'tablet offline' alert is up (None: not known since the start)

    # ---- the WebSocket's hooks (host time: a tablet heartbeats in wall time, whatever [server] time_scale) ----
    def kiosk_connected(self, device: str) -> None:
        self.presence.connected(device, self.core.host_now())

    def kiosk_seen(self, device: str) -> None:
        self.presence.seen(device, self.core.host_now())

    def kiosk_gone(self, device: str) -> None:
        self.presence.disconnected(device, self.core.host_now())

    # ---- what others ask -------------------------------------------------------------------------
    def kiosk_online(self) -> bool:
        return bool(self.presence.online(self.core.host_now()))

    def offline_for(self) -> float:
        """[s] host time since no kiosk is online (0 while one is)."""
        return self.presence.offline_for(self.core.host_now())

    def kiosk_view(self, device: str) -> dict[str, Any]:
        """online and last_seen (UTC ISO, None if never) of one kiosk."""
        t = self.core.host_now()
        seen = self.presence.last_seen(device)
        return {
            "online": self.presence.is_online(device, t),
            "last_seen": None if seen is None else iso(self._epoch_at(seen)),
        }

    def _epoch_at(self, host_t: float) -> float:
        """The robot's UNIX time [s] at host time ``host_t`` (its clock runs time_scale times as fast)."""
        return self.core.epoch_now() - (self.core.host_now() - host_t) * self.core.time_scale()

    async def seen(self, occurrence_id: int, ask: int, device: str | None) -> dict[str, Any]:
        """The kiosk shows a reminder: only now does the occurrence count as shown."""
        key = device or "tablet"
        self.presence.seen(key, self.core.host_now())
        label = next((d.label for d in self.core.tokens.devices() if d.id == device), key)
        return await self.core.component("reminders").seen(occurrence_id, ask, f"tablet '{label}'")

    # ---- the 'tablet offline' alert --------------------------------------------------------------
    async def _watch_presence(self) -> None:
        while True:
            await self._check_presence()
            await self.core.sleep(WATCH_PERIOD)

    async def _check_presence(self) -> None:
        if not self.core.has_component("alerts"):
            return
        alerts = self.core.component("alerts")
        offline = self.offline_for()
        if offline >= self.cfg.offline_alert_after and not self._alerted:
            message = f"tablet offline: no kiosk connected for {offline:.0f} s"
            last = max((s for s in map(self.presence.last_seen, self.presence.kiosks) if s is not None), default=None)
            minutes = max(1, round(offline / 60))
            words = say("tablet.offline", minutes=minutes)
            if last is not None:
                seen = self._epoch_at(last)
                message += f" (last seen {iso(seen)})"
                words = say("tablet.offline_seen", minutes=minutes, at=At(seen))
            try:
                await alerts.raise_alert("device_fault", "warning", message, source="tablet", dedupe_key=OFFLINE_KEY,
                                         words=words, title=say("title.tablet_offline"))
            except MobikaError as err:
                log.error("raising the tablet offline alert failed: %s", err)
                return
            self._alerted = True
        elif offline == 0.0 and self._alerted is not False:
            await alerts.resolve_condition(OFFLINE_KEY, "robot: a kiosk is online again")
            self._alerted = False
