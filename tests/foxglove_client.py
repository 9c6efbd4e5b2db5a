"""A Foxglove WebSocket client (the protocol Foxglove itself speaks): subscribes to every channel
the server advertises and collects the decoded messages.  For the live tests and the bench."""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")


@dataclass
class Received:
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)  # id -> advertised channel
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)  # topic -> (time, payload)
    server_info: dict[str, Any] | None = None
    subprotocol: str | None = None

    def json_bodies(self, topic: str) -> list[dict[str, Any]]:
        return [json.loads(data) for _, data in self.messages.get(topic, [])]


async def collect(
    url: str, until: threading.Event, connect_timeout_s: float = 60.0, skip: frozenset[str] = frozenset()
) -> Received:
    """Connect (retrying until the server is up), subscribe to everything, read until ``until``."""
    import websockets

    out = Received()
    deadline = time.monotonic() + connect_timeout_s
    while True:
        try:
            ws = await websockets.connect(url, subprotocols=list(SUBPROTOCOLS), max_size=None)  # type: ignore[arg-type]
            break
        except OSError:
            if time.monotonic() > deadline or until.is_set():
                raise
            await asyncio.sleep(0.2)
    out.subprotocol = ws.subprotocol
    by_subscription: dict[int, str] = {}
    next_id = 1
    async with ws:
        while not until.is_set():
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=0.5)
            except TimeoutError:
                continue
            except Exception:  # the server went away at the end of the flight
                break
            if isinstance(raw, str):
                msg = json.loads(raw)
                if msg.get("op") == "serverInfo":
                    out.server_info = msg
                elif msg.get("op") == "advertise":
                    subs = []
                    for ch in msg["channels"]:
                        out.channels[ch["id"]] = ch
                        if ch["topic"] in skip:
                            continue
                        by_subscription[next_id] = ch["topic"]
                        subs.append({"id": next_id, "channelId": ch["id"]})
                        next_id += 1
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            if raw[0] == 0x01:  # message data: subscription id, log time, payload
                sub_id, log_ns = struct.unpack_from("<IQ", raw, 1)
                topic = by_subscription.get(sub_id)
                if topic is not None:
                    out.messages.setdefault(topic, []).append((log_ns, bytes(raw[13:])))
    return out


class BackgroundClient:
    """:func:`collect` on a thread of its own, for the length of a flight."""

    def __init__(self, url: str) -> None:
        self.stop = threading.Event()
        self.result: Received | None = None
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(url,), daemon=True)
        self._thread.start()

    def _run(self, url: str) -> None:
        try:
            self.result = asyncio.run(collect(url, self.stop))
        except BaseException as exc:  # reported by finish()
            self.error = exc

    def finish(self, timeout_s: float = 10.0) -> Received:
        self.stop.set()
        self._thread.join(timeout_s)
        if self.error is not None:
            raise self.error
        assert self.result is not None, "the client never finished"
        return self.result


def _main() -> None:
    """``python -m tests.foxglove_client URL``: collect until SIGTERM/SIGINT, then print how many
    messages each topic brought (the bench runs the viewer in its own process, as Foxglove is)."""
    import signal
    import sys

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    skip = frozenset(sys.argv[2].split(",")) if len(sys.argv) > 2 else frozenset()
    received = asyncio.run(collect(sys.argv[1], stop, skip=skip))
    print(json.dumps({topic: len(v) for topic, v in received.messages.items()}), flush=True)


if __name__ == "__main__":
    _main()
