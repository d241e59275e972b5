"""The simulated traction battery: energy drained by idle and motion power, charged CC/CV on the dock's contacts."""

from __future__ import annotations

from ..config import BatteryConfig
from ..messages import BatteryState
from .dock import ChargerSim, cc_cv_current

INTERNAL_RESISTANCE = 0.15  # [ohm] sag under load, rise under charge
RECHARGE_BELOW = 0.95  # a charger that terminated starts again once the state of charge falls below this


class SimBattery:
    """Stored energy [Wh]; power [W] = idle + motion * |v| / max_linear; charge current [A] while on the dock."""

    def __init__(
        self, battery: BatteryConfig, start_soc: float, idle_w: float, motion_w: float,
        charger: ChargerSim | None = None,
    ) -> None:
        self.cfg = battery
        self.charger = charger or ChargerSim()
        self.energy_wh = battery.capacity_wh * start_soc
        self.idle_w, self.motion_w = idle_w, motion_w
        self.power_w = idle_w
        self.charge_a = 0.0
        self.contact = False
        self._terminated = False

    @property
    def soc(self) -> float:
        return max(0.0, min(1.0, self.energy_wh / self.cfg.capacity_wh))

    def open_circuit(self) -> float:
        c = self.cfg
        return c.v_empty + self.soc * (c.v_full - c.v_empty)

    def step(self, dt: float, speed_fraction: float, contact: bool = False) -> None:
        """Drain for dt [s] at the given share |v| / max_linear [0..1] of full speed; charge if ``contact``."""
        self.power_w = self.idle_w + self.motion_w * min(abs(speed_fraction), 1.0)
        self.contact = contact
        if not contact or self.soc < RECHARGE_BELOW:
            self._terminated = False
        charge = 0.0 if not contact or self._terminated else cc_cv_current(
            self.open_circuit(), INTERNAL_RESISTANCE, self.charger
        )
        self._terminated = contact and charge == 0.0
        self.charge_a = charge
        gained = charge * self.open_circuit() if charge else 0.0  # [W]
        self.energy_wh = min(self.cfg.capacity_wh, max(0.0, self.energy_wh + (gained - self.power_w) * dt / 3600.0))

    def state(self, stamp: float) -> BatteryState:
        """Current > 0 discharging; while the charger feeds it, the net (negative) current and ``charging``."""
        ocv = self.open_circuit()
        load = self.power_w / ocv if self.soc > 0.0 else 0.0
        current = load - self.charge_a
        return BatteryState(stamp, ocv - INTERNAL_RESISTANCE * current, current, self.soc, self.charge_a > 0.0)
