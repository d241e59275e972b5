"""A GRBL 1.1 controller on a pty, moving the simulator's tablet axis along Z (machine coordinates in mm).

Emulated: the welcome and homing lock after power-up and reset, realtime ``?``/``!``/``~``/0x85/0x18 picked out
of the stream, ``$H`` (``ok`` once homed, lines queued meanwhile, ``?`` ignored while homing as GRBL does),
``$X``, ``$J=`` jogs and G0/G1 moves with GRBL's errors (8: not idle, 9: locked in alarm, 15: beyond travel,
16/20/22/26: bad commands), ALARM:3/6 on a reset during motion/homing, ``$$`` with the settings of a Z axis
homing to min. Faults on demand: :meth:`hard_limit` (ALARM:1, then the critical-event lock: silent, even to
``?``, until a soft reset) and ``homing_fail`` (ALARM:8/9 after ``homing_fail_after`` [s] of homing, then GRBL
resets itself and greets again). The simulator sets the speed (the feed word is ignored) and refuses to move an
unhomed axis, so a jog after ``$X`` without homing answers error:9.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

from ...clock import Clock
from ..serial.pty import PtyEmulator
from .grbl_codec import height_from_z, z_from_height

if TYPE_CHECKING:
    from ...sim.simulator import Simulator

_WORD = re.compile(r"([A-Z])(-?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+))")
_MAX_LINE = 80  # [chars] GRBL's LINE_BUFFER_SIZE


def preprocess(raw: bytes) -> str:
    """GRBL's line pre-parser: comments and blanks removed, letters upper-cased."""
    text = raw.decode("latin-1")
    text = re.sub(r"\([^)]*\)", "", text.split(";", 1)[0])
    return "".join(ch for ch in text if not ch.isspace()).upper()


class GrblEmulator(PtyEmulator):
    """GRBL 1.1 on a pty; ``z_at_min`` [mm] is machine Z at the axis' min_height (as in GrblConfig)."""

    def __init__(
        self,
        sim: Simulator,
        clock: Clock,
        *,
        z_at_min: float = 0.0,
        homing_lock: bool = True,
        homing_enabled: bool = True,
        boot_delay: float = 0.0,
        version: str = "1.1h",
        name: str = "mobika-axis",
        homing_fail: int | None = None,
        homing_fail_after: float = 0.2,
        seek_rate: float = 500.0,
    ) -> None:
        super().__init__(clock, name)
        self.baudrate = 115200
        self.sim, self.axis = sim, sim.cfg.axis
        self.z_at_min, self.homing_lock, self.homing_enabled = z_at_min, homing_lock, homing_enabled
        self.boot_delay, self.version = boot_delay, version
        self.homing_fail, self.homing_fail_after = homing_fail, homing_fail_after
        self.critical = False  # a hard/soft limit: everything but a soft reset is ignored
        self._homing_since = 0.0
        travel = (self.axis.max_height - self.axis.min_height) * 1000.0
        self.settings = {
            20: 1.0, 21: 1.0, 22: 1.0 if homing_enabled else 0.0, 23: 4.0, 24: 25.0, 25: seek_rate, 26: 250.0,
            27: 1.0, 112: 5000.0, 122: 100.0, 132: travel,
        }
        self.alarm = homing_lock and homing_enabled
        self.homing = False
        self.hold: int | None = None
        self.motion: str | None = None  # "jog" or "run" while a move is executing
        self._held_target: float | None = None
        self._booted_at = 0.0
        self._buf = b""
        self._overflow = False
        self._lines: list[bytes] = []
        self._send_wco = True
        self._welcome_due = False
        self.received: list[tuple[float, bytes]] = []  # (robot time [s], command line) for tests

    # ---- power and reset ---------------------------------------------------------------------

    def boot(self) -> None:
        """Power-up: locked in alarm when homing is enabled (HOMING_INIT_LOCK), welcome after the bootloader."""
        self._booted_at = self.clock.now()
        self.alarm = self.homing_lock and self.homing_enabled
        self.critical = False
        self._stop_all()
        self._welcome_due = self.boot_delay > 0.0
        if not self._welcome_due:
            self._welcome()

    def vanish(self) -> None:
        super().vanish()
        self._stop_all()

    def _stop_all(self) -> None:
        if self.homing or self.motion is not None:
            self.sim.axis_stop()
        self.homing, self.hold, self.motion, self._held_target = False, None, None, None
        self._buf, self._lines, self._overflow = b"", [], False

    def _welcome(self) -> None:
        self._send_wco = True
        self.send(f"\r\nGrbl {self.version} ['$' for help]\r\n".encode("ascii"))
        if self.alarm:
            self._say("[MSG:'$H'|'$X' to unlock]")

    def hard_limit(self) -> None:
        """A limit switch tripped outside homing: stop dead, ALARM:1, and wait for a soft reset (GRBL 1.1)."""
        self._stop_all()
        self.alarm = self.critical = True
        self._say("ALARM:1")
        self._say("[MSG:Reset to continue]")

    def _soft_reset(self) -> None:
        self.critical = False
        if self.homing:
            self._stop_all()
            self.alarm = True
            self._say("ALARM:6")
        elif self._moving():
            self._stop_all()
            self.alarm = True
            self._say("ALARM:3")
        else:
            self._stop_all()
        self._welcome()

    # ---- bytes in ----------------------------------------------------------------------------

    def _booting(self) -> bool:
        return self.clock.now() - self._booted_at < self.boot_delay

    def receive(self, data: bytes) -> None:
        if self._booting():
            return
        if self.critical:
            if 0x18 in data:
                self._soft_reset()
            return
        for byte in data:
            if byte == 0x3F or byte == 0x21 or byte == 0x7E or byte == 0x18 or byte >= 0x80:
                self._realtime(byte)
            elif byte in (0x0A, 0x0D):
                self._lines.append(b"\x00" if self._overflow else self._buf)
                self._buf, self._overflow = b"", False
            elif len(self._buf) < _MAX_LINE:
                self._buf += bytes((byte,))
            else:
                self._overflow = True
        self._drain()

    def _realtime(self, byte: int) -> None:
        if byte == 0x18:
            self._soft_reset()
        elif byte == 0x3F:
            if not self.homing:
                self._say(self.status_report())
        elif byte == 0x21:
            self._feed_hold()
        elif byte == 0x7E and self.hold is not None:
            self.hold = None
            if self._held_target is not None and self.sim.axis_move_to(self._held_target):
                self.motion = "run"
            self._held_target = None
        elif byte == 0x85 and self.motion == "jog":
            self.sim.axis_stop()
            self.motion = None

    def _feed_hold(self) -> None:
        if self.alarm or self.homing:
            return
        if self.motion == "jog":
            self.sim.axis_stop()
            self.motion = None
        elif self.motion == "run":
            self._held_target = self.sim.axis_state().target
            self.sim.axis_stop()
            self.motion, self.hold = None, 0
        elif self.hold is None:
            self.hold = 0

    def _drain(self) -> None:
        while self._lines and not self.homing:
            self._execute(self._lines.pop(0))

    # ---- lines -------------------------------------------------------------------------------

    def _say(self, text: str) -> None:
        self.send(text.encode("ascii") + b"\r\n")

    def _execute(self, raw: bytes) -> None:
        self.received.append((self.clock.now(), raw))
        if raw == b"\x00":
            return self._say("error:11")
        line = preprocess(raw)
        if line.startswith("$"):
            code = self._system(line)
        elif line:
            code = self._gcode(line)
        else:
            code = 0
        if code is not None:
            self._say("ok" if code == 0 else f"error:{code}")

    def _system(self, line: str) -> int | None:
        if line == "$H":
            if not self.homing_enabled:
                return 5
            if self.state() not in ("Idle", "Alarm"):
                return 8
            self.hold, self.motion, self.homing = None, None, True
            self._homing_since = self.clock.now()
            self.sim.axis_home()
            return None
        if line == "$$":
            for key, value in sorted(self.settings.items()):
                self._say(f"${key}={value:.3f}" if key not in (20, 21, 22, 23) else f"${key}={value:.0f}")
            return 0
        if line == "$X":
            if self.alarm:
                self.alarm = False
                self._say("[MSG:Caution: Unlocked]")
            return 0
        if line.startswith("$J"):
            if self.state() not in ("Idle", "Jog"):
                return 8
            if not line.startswith("$J="):
                return 3
            return self._move(line[3:], jog=True)
        return 3

    def _gcode(self, line: str) -> int:
        if self.alarm or self.motion == "jog":
            return 9
        return self._move(line, jog=False)

    def _move(self, words: str, jog: bool) -> int:
        parsed = _WORD.findall(words)
        if "".join(a + b for a, b in parsed) != words:
            return 1 if not jog else 16
        gs = {float(v) for k, v in parsed if k == "G"}
        allowed = {20.0, 21.0, 53.0, 90.0, 91.0} | (set() if jog else {0.0, 1.0})
        if not gs <= allowed or any(k not in "GXYZF" for k, _ in parsed):
            return 16 if jog else 20
        z = [float(v) for k, v in parsed if k == "Z"]
        if not z:
            return 26
        if jog and not any(k == "F" for k, _ in parsed):
            return 22
        target = z[-1] * (25.4 if 20.0 in gs else 1.0)
        if 91.0 in gs:
            target += z_from_height(self.sim.axis_state().height, self.z_at_min, self.axis.min_height)
        height = height_from_z(target, self.z_at_min, self.axis.min_height)
        if not self.axis.min_height - 1e-9 <= height <= self.axis.max_height + 1e-9:
            return 15 if jog else 33
        if not self.sim.axis_move_to(height):
            return 9
        self.motion = "jog" if jog else "run"
        return 0

    # ---- state -------------------------------------------------------------------------------

    def _moving(self) -> bool:
        return self.motion is not None and self.sim.axis_state().moving

    def state(self) -> str:
        if self.homing:
            return "Home"
        if self.alarm:
            return "Alarm"
        if self.hold is not None:
            return f"Hold:{self.hold}"
        if self._moving():
            return "Jog" if self.motion == "jog" else "Run"
        return "Idle"

    def status_report(self) -> str:
        """A report as GRBL 1.1 prints it with $10=1 (MPos), e.g. ``<Idle|MPos:0.000,0.000,12.500|FS:0,0>``."""
        st = self.sim.axis_state()
        z = z_from_height(st.height, self.z_at_min, self.axis.min_height)
        feed = self.axis.speed * 60000.0 if st.moving else 0.0
        fields = [self.state(), f"MPos:0.000,0.000,{z:.3f}", f"FS:{feed:.0f},0"]
        if st.lower_limit or st.upper_limit:
            fields.append("Pn:Z")
        if self._send_wco:
            fields.append("WCO:0.000,0.000,0.000")
            self._send_wco = False
        return "<" + "|".join(fields) + ">"

    def tick(self) -> None:
        if self._welcome_due and not self._booting():
            self._welcome_due = False
            self._welcome()
        if self.homing and self.homing_fail is not None and self.clock.now() - self._homing_since > self.homing_fail_after:
            self._stop_all()
            self.alarm = True
            self._say(f"ALARM:{self.homing_fail}")
            self._welcome()  # GRBL resets itself after a failed homing cycle
        elif self.homing and self.homing_fail is None:  # a failing cycle never completes, however slow the ticks
            st = self.sim.axis_state()
            if st.homed and not st.moving:
                self.homing, self.alarm = False, False
                self._say("ok")
        elif self.motion is not None and not self.sim.axis_state().moving:
            self.motion = None
        self._drain()
