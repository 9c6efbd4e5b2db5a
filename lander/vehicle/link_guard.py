"""One vehicle, one system: a UDP guard between a ``udpin://`` port and MAVSDK.

MAVSDK takes every packet with the vehicle's system id for the vehicle, from wherever it came:
a second PX4 SITL, a `lander sim-vehicle`, or a bench on the same port made the flight mode flip
every 0.5 s and ended a flight as "landed" at search altitude.  The guard listens on the mission's
port itself, binds to the first source address that sends an autopilot's HEARTBEAT (component 1,
of ``connection.system_id`` when set), forwards that peer's datagrams to MAVSDK on a private
loopback port and MAVSDK's back to it, and drops every other source with one warning each.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

import structlog

log = structlog.get_logger("lander.vehicle")

_HEARTBEAT = 0
_AUTOPILOT_COMPONENT = 1


def mavlink_header(data: bytes) -> tuple[int, int, int] | None:
    """(system id, component id, message id) of a datagram's first MAVLink packet, v1 or v2."""
    if len(data) >= 10 and data[0] == 0xFD:
        return data[5], data[6], data[7] | (data[8] << 8) | (data[9] << 16)
    if len(data) >= 6 and data[0] == 0xFE:
        return data[3], data[4], data[5]
    return None


@dataclass
class GuardStats:
    forwarded: int = 0
    dropped: int = 0
    foreign: dict[tuple[str, int], int] = field(default_factory=dict)  # source -> its system id


class _Side(asyncio.DatagramProtocol):
    def __init__(self, on_datagram: object) -> None:
        self.on_datagram = on_datagram
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]  # a datagram endpoint's transport

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.on_datagram(data, addr)  # type: ignore[operator]


class LinkGuard:
    def __init__(self, host: str, port: int, system_id: int | None = None) -> None:
        self._host = host
        self._port = port
        self._system_id = system_id
        self.peer: tuple[str, int] | None = None  # the vehicle's address, once bound
        self.stats = GuardStats()
        self._outside: _Side | None = None
        self._inside: _Side | None = None
        self._mavsdk_port = 0

    async def start(self) -> str:
        """Open both sides; the url MAVSDK should connect to."""
        import socket

        loop = asyncio.get_running_loop()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            self._mavsdk_port = int(s.getsockname()[1])
        _, self._outside = await loop.create_datagram_endpoint(
            lambda: _Side(self._from_outside), local_addr=(self._host, self._port)
        )
        _, self._inside = await loop.create_datagram_endpoint(
            lambda: _Side(self._from_mavsdk), local_addr=("127.0.0.1", 0)
        )
        return f"udpin://127.0.0.1:{self._mavsdk_port}"

    def _from_outside(self, data: bytes, addr: tuple[str, int]) -> None:
        if self.peer is None:
            header = mavlink_header(data)
            if header is not None:
                sysid, compid, msgid = header
                wanted = self._system_id is None or sysid == self._system_id
                if msgid == _HEARTBEAT and compid == _AUTOPILOT_COMPONENT and wanted:
                    self.peer = addr
                    log.info("link bound to one vehicle", source=f"{addr[0]}:{addr[1]}", system_id=sysid)
        if addr != self.peer:
            self.stats.dropped += 1
            if self.peer is not None and addr not in self.stats.foreign:
                header = mavlink_header(data)
                sysid = header[0] if header else -1
                self.stats.foreign[addr] = sysid
                log.warning(
                    "a second MAVLink source on the vehicle's port is ignored",
                    source=f"{addr[0]}:{addr[1]}",
                    system_id=sysid,
                    vehicle=f"{self.peer[0]}:{self.peer[1]}",
                )
            return
        if self._inside is None or self._inside.transport is None:
            return  # still opening
        self.stats.forwarded += 1
        self._inside.transport.sendto(data, ("127.0.0.1", self._mavsdk_port))

    def _from_mavsdk(self, data: bytes, addr: tuple[str, int]) -> None:
        if self.peer is None or self._outside is None or self._outside.transport is None:
            return  # nothing to talk to yet: MAVSDK's heartbeats wait for the vehicle
        self._outside.transport.sendto(data, self.peer)

    def close(self) -> None:
        for side in (self._outside, self._inside):
            if side is not None and side.transport is not None:
                side.transport.close()
