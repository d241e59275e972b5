"""The ros_arduino_bridge serial protocol: commands end with CR, each gets one reply line (no I/O here).

Facts from the firmware (ROSArduinoBridge.ino, commands.h): a command is one letter and up to two
space-separated arguments, terminated by ``\\r``; every reply is printed with ``Serial.println`` (``\\r\\n``);
an unknown letter (or a base command in firmware built without ``USE_BASE``) answers ``Invalid Command``.
Arguments are parsed with ``atoi`` into a 16-bit ``int`` on AVR, so motor targets are limited to ±32767.
"""

from __future__ import annotations

import re

from ...errors import DeviceError

INT16_MAX = 32767
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
INVALID_COMMAND = b"Invalid Command"

_INT = re.compile(rb"[ \t]*(-?[0-9]{1,11})[ \t]*")
_PAIR = re.compile(rb"[ \t]*(-?[0-9]{1,11}) +(-?[0-9]{1,11})[ \t]*")


class ReplyError(DeviceError):
    """A reply line that is not what the command expects."""


class InvalidCommandReply(ReplyError):
    """The firmware answered ``Invalid Command`` (unknown letter, or a feature compiled out); ``command`` is what
    it refused (filled in by whoever sent it)."""

    command = ""


def _command(letter: str, *args: int) -> bytes:
    return " ".join([letter, *(str(int(a)) for a in args)]).encode("ascii") + b"\r"


def _pin(pin: int) -> int:
    if not 0 <= pin <= 69:
        raise ValueError(f"pin {pin} out of range 0..69")
    return pin


def encode_get_baudrate() -> bytes:
    """``b``: the firmware prints its baud rate."""
    return b"b\r"


def encode_read_encoders() -> bytes:
    """``e``: the firmware prints the left and right encoder counts."""
    return b"e\r"


def encode_reset_encoders() -> bytes:
    """``r``: zero both encoders (and the PID state); answers OK."""
    return b"r\r"


def encode_motor_speeds(left: int, right: int) -> bytes:
    """``m L R``: target encoder ticks per PID frame for the left and right wheel; answers OK."""
    for v in (left, right):
        if not -INT16_MAX <= v <= INT16_MAX:
            raise ValueError(f"motor target {v} ticks/frame exceeds the firmware's 16-bit range")
    return _command("m", left, right)


def encode_update_pid(kp: int, kd: int, ki: int, ko: int) -> bytes:
    """``u Kp:Kd:Ki:Ko``: new integer PID gains for both wheels; answers OK."""
    for v in (kp, kd, ki, ko):
        if not 0 <= v <= INT16_MAX:
            raise ValueError(f"PID gain {v} out of range 0..{INT16_MAX}")
    return f"u {kp}:{kd}:{ki}:{ko}".encode("ascii") + b"\r"


def encode_digital_read(pin: int) -> bytes:
    """``d PIN``: the firmware prints 0 or 1."""
    return _command("d", _pin(pin))


def encode_analog_read(pin: int) -> bytes:
    """``a PIN``: the firmware prints the ADC reading 0..1023 of analog input PIN (0 = A0)."""
    return _command("a", _pin(pin))


def encode_digital_write(pin: int, value: int) -> bytes:
    """``w PIN 0|1``: set a digital output (1 on an input pin enables its pull-up on AVR); answers OK."""
    if value not in (0, 1):
        raise ValueError("digital value must be 0 or 1")
    return _command("w", _pin(pin), value)


def encode_analog_write(pin: int, value: int) -> bytes:
    """``x PIN 0..255``: PWM output; answers OK."""
    if not 0 <= value <= 255:
        raise ValueError("PWM value must be 0..255")
    return _command("x", _pin(pin), value)


def encode_pin_mode(pin: int, output: bool) -> bytes:
    """``c PIN 0|1``: pin mode INPUT (0) or OUTPUT (1); answers OK."""
    return _command("c", _pin(pin), int(output))


def _strip(line: bytes) -> bytes:
    line = line.rstrip(b"\r\n")
    if line.strip() == INVALID_COMMAND:
        raise InvalidCommandReply("the firmware answered 'Invalid Command'")
    return line


def parse_ok(line: bytes) -> None:
    """Check an ``OK`` acknowledgement."""
    if _strip(line).strip() != b"OK":
        raise ReplyError(f"expected OK, got {line[:40]!r}")


def parse_int(line: bytes) -> int:
    """A single integer reply (``b``, ``a``, ``d``); ``b`` prints a leading space."""
    m = _INT.fullmatch(_strip(line))
    if m is None:
        raise ReplyError(f"expected an integer, got {line[:40]!r}")
    value = int(m.group(1))
    if not INT32_MIN <= value <= INT32_MAX:
        raise ReplyError(f"integer {value} exceeds 32 bits")
    return value


def parse_digital(line: bytes) -> bool:
    """A ``d`` reply: the pin level."""
    value = parse_int(line)
    if value not in (0, 1):
        raise ReplyError(f"digital level must be 0 or 1, got {value}")
    return value == 1


def parse_analog(line: bytes, adc_max: int = 1023) -> int:
    """An ``a`` reply: the ADC count 0..adc_max."""
    value = parse_int(line)
    if not 0 <= value <= adc_max:
        raise ReplyError(f"ADC reading {value} outside 0..{adc_max}")
    return value


def parse_encoders(line: bytes) -> tuple[int, int]:
    """An ``e`` reply ``"L R"``: the two signed 32-bit encoder counts."""
    m = _PAIR.fullmatch(_strip(line))
    if m is None:
        raise ReplyError(f"expected two encoder counts, got {line[:40]!r}")
    left, right = int(m.group(1)), int(m.group(2))
    for v in (left, right):
        if not INT32_MIN <= v <= INT32_MAX:
            raise ReplyError(f"encoder count {v} exceeds 32 bits")
    return left, right
