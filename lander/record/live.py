"""Foxglove live: the recorder's channels served over the Foxglove WebSocket protocol while flying
(`lander fly --live [PORT]`), through Foxglove's own SDK (``foxglove-sdk``).

The recorder's writer thread hands every message it writes, already encoded, to
:meth:`LiveServer.publish`; the SDK queues it to each subscribed client on threads of its own
(Rust, outside the GIL), so neither the control loop nor the writer waits on a viewer.  A
client that cannot keep up loses messages on its own connection (the SDK's backlog), never the
recording's.
"""

from __future__ import annotations

from typing import Any

DEFAULT_PORT = 8765


class LiveError(RuntimeError):
    """The server could not start (the port taken, most often)."""


class LiveServer:
    def __init__(self, port: int = DEFAULT_PORT, host: str = "0.0.0.0") -> None:
        import foxglove  # local: only a live flight needs it

        self._foxglove = foxglove
        self._context = foxglove.Context()
        self._channels: dict[str, Any] = {}
        try:
            self._server = foxglove.start_server(name="lander", host=host, port=port, context=self._context)
        except Exception as exc:  # the SDK raises its own error type for a bound port
            raise LiveError(f"cannot serve Foxglove live on {host}:{port}: {exc}") from exc
        self.port = int(self._server.port)
        self.host = host

    def add_channel(
        self, topic: str, message_encoding: str, schema_name: str, schema_encoding: str, schema: bytes
    ) -> None:
        fg = self._foxglove
        self._channels[topic] = fg.Channel(
            topic,
            schema=fg.Schema(name=schema_name, encoding=schema_encoding, data=schema),
            message_encoding=message_encoding,
            context=self._context,
        )

    def publish(self, topic: str, log_time_ns: int, data: bytes) -> None:
        channel = self._channels.get(topic)
        if channel is not None:
            channel.log(data, log_time=log_time_ns)

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"ws://{host}:{self.port}"

    def stop(self) -> None:
        for channel in self._channels.values():
            channel.close()
        self._channels.clear()
        self._server.stop()
