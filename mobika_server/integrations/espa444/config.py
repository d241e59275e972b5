"""Config of an ESPA 4.4.4 paging target: the serial port, line settings, the pager's call address, timeouts."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ...config_base import Section


class EspaTarget(Section):
    type: Literal["espa444"]
    port: str = Field(..., min_length=1, max_length=200, description="serial device of the paging system")
    baudrate: Literal[1200, 2400, 4800, 9600, 19200] = Field(9600, description="[bit/s] as set on the paging system")
    call_address: str = Field(..., pattern=r"^[0-9]{1,16}$", description="pager / beeper number to call")
    beep_code: int | None = Field(None, ge=1, le=9, description="record 3: beep coding of the pager, None to omit")
    call_type: int | None = Field(None, ge=1, le=9, description="record 4: call type, None to omit")
    priority: int | None = Field(None, ge=1, le=9, description="record 6: priority (1 highest on most systems)")
    own_address: str = Field("1", pattern=r"^[1-9A-Za-z]$", description="this station's address (ESPA: 1..9)")
    pager_address: str = Field("2", pattern=r"^[1-9A-Za-z]$", description="the paging system's address")
    answer_timeout: float = Field(3.0, ge=0.1, le=30, description="[s] wait for ACK/NAK/EOT before retrying")
    attempts: int = Field(3, ge=1, le=10, description="transmissions of one call before it fails")
    poll_interval: float = Field(30.0, ge=0, le=3600, description="[s] link check by polling the pager, 0: never")
    max_message: int = Field(64, ge=8, le=160, description="[characters] longest display text the pagers show")
