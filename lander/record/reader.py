"""Reading a flight log back: streamed record by record, so a truncated file yields what it holds.

A log cut short (a SIGKILL, a full disk) ends without its summary; the reader then reports where
it stopped and returns every complete chunk before that point.  A file that is not MCAP, or that a
different format version of lander wrote, is refused with a message saying so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from lander.record.codec import decode_json
from lander.record.protobuf import ProtobufError, decode_image
from lander.record.schemas import FORMAT_VERSION


class LogError(Exception):
    """The file cannot be replayed at all."""


@dataclass
class FlightLog:
    path: Path
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, int, dict[str, Any]]]] = field(
        default_factory=dict
    )  # topic -> (log, pub, body); an image's body is {"sequence": n, "image": DecodedImage}
    truncated: str | None = None  # why reading stopped early, if it did
    message_count: int = 0

    def topic(self, name: str) -> list[dict[str, Any]]:
        return [body for _, _, body in self.messages.get(name, [])]

    @property
    def ticks(self) -> list[dict[str, Any]]:
        return sorted(self.topic("/tick"), key=lambda b: int(b["seq"]))

    @property
    def start_time_s(self) -> float:
        run = self.metadata.get("run")
        if run is None:
            raise LogError(f"{self.path}: no run metadata (the run never reached its first tick)")
        return float(run["start_time_s"])

    @property
    def clock_offset_ns(self) -> int:
        """Wall clock minus lander's clock, ns: log times and Foxglove timestamps are wall-clock,
        the bodies' ``time_s`` lander's own (0 in logs from before wall-clock log times)."""
        for name, key in (("run", "clock_offset_ns"), ("clock", "offset_ns")):
            value = self.metadata.get(name, {}).get(key)
            if value:
                return int(value)
        return 0

    @property
    def end_time_s(self) -> float | None:
        ticks = self.ticks
        return float(ticks[-1]["time_s"]) if ticks else None


def _decode(log: FlightLog, channel: Channel, record: Message) -> dict[str, Any]:
    if channel.message_encoding == "protobuf":
        schema = log.schemas.get(channel.schema_id)
        try:
            image = decode_image(schema.name if schema else "", record.data)
        except ProtobufError as exc:
            raise ValueError(f"{channel.topic}: {exc}") from exc
        return {"sequence": record.sequence, "image": image}
    body = decode_json(record.data)
    if not isinstance(body, dict):
        raise ValueError(f"{channel.topic}: a message that is not a JSON object")
    return body


def read_log(path: str | Path, topics: set[str] | None = None) -> FlightLog:
    p = Path(path)
    if not p.is_file():
        raise LogError(f"{p}: no such file")
    out = FlightLog(p)
    try:
        stream = p.open("rb")
    except OSError as exc:
        raise LogError(f"{p}: cannot open: {exc.strerror or exc}") from exc
    with stream:
        reader = StreamReader(stream, record_size_limit=1 << 30)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    out.schemas[record.id] = record
                elif isinstance(record, Channel):
                    out.channels[record.id] = record
                elif isinstance(record, Metadata):
                    out.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Message):
                    channel = out.channels.get(record.channel_id)
                    if channel is None or (topics is not None and channel.topic not in topics):
                        continue
                    body = _decode(out, channel, record)
                    out.messages.setdefault(channel.topic, []).append(
                        (record.log_time, record.publish_time, body)
                    )
                    out.message_count += 1
        except Exception as exc:  # the format's reader raises many kinds on a cut-off file
            if not out.metadata and not out.channels:
                raise LogError(f"{p}: not a readable MCAP flight log ({type(exc).__name__}: {exc})") from exc
            out.truncated = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    meta = out.metadata.get("lander")
    if meta is None:
        raise LogError(f"{p}: not a lander flight log (no `lander` metadata)")
    if meta.get("format_version") != FORMAT_VERSION:
        raise LogError(
            f"{p}: written by lander {meta.get('version', '?')} in log format "
            f"{meta.get('format_version', '?')}; this lander reads format {FORMAT_VERSION}"
        )
    return out
