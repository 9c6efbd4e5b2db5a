"""Protobuf for the image channels: Foxglove's ``foxglove.CompressedImage`` and ``foxglove.RawImage``.

Images are the one place JSON costs too much: base64 adds a third to the bytes and a pass over
them.  Two fixed messages do not justify the protobuf runtime, so they are encoded here by hand,
with the ``FileDescriptorSet`` that MCAP carries as their schema (what Foxglove decodes them by).
Field numbers and types are Foxglove's (``schemas/proto/foxglove/*.proto`` in foxglove-sdk).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

# wire types
_VARINT, _I64, _LEN, _I32 = 0, 1, 2, 5
# google/protobuf/descriptor.proto enums
_OPTIONAL = 1
_INT64, _INT32, _FIXED32, _STRING, _MESSAGE, _BYTES = 3, 5, 7, 9, 11, 12

COMPRESSED_IMAGE = "foxglove.CompressedImage"
RAW_IMAGE = "foxglove.RawImage"

# message -> (field name, number, type); order is the .proto's
_FIELDS: dict[str, tuple[tuple[str, int, int], ...]] = {
    COMPRESSED_IMAGE: (
        ("timestamp", 1, _MESSAGE),
        ("frame_id", 4, _STRING),
        ("data", 2, _BYTES),
        ("format", 3, _STRING),
    ),
    RAW_IMAGE: (
        ("timestamp", 1, _MESSAGE),
        ("frame_id", 7, _STRING),
        ("width", 2, _FIXED32),
        ("height", 3, _FIXED32),
        ("encoding", 4, _STRING),
        ("step", 5, _FIXED32),
        ("data", 6, _BYTES),
    ),
}
_TIMESTAMP_FIELDS = (("seconds", 1, _INT64), ("nanos", 2, _INT32))


def _varint(n: int) -> bytes:
    if n < 0:
        n += 1 << 64  # int64 negatives: ten bytes of two's complement, as protobuf does
    out = bytearray()
    while True:
        byte = n & 0x7F
        n >>= 7
        if n:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def _key(number: int, wire: int) -> bytes:
    return _varint(number << 3 | wire)


def _len(number: int, payload: bytes | bytearray | memoryview) -> list[bytes | bytearray | memoryview]:
    return [_key(number, _LEN), _varint(len(payload)), payload]


def _timestamp(stamp_ns: int) -> bytes:
    seconds, nanos = divmod(stamp_ns, 1_000_000_000)
    out = b""
    if seconds:
        out += _key(1, _VARINT) + _varint(seconds)
    if nanos:
        out += _key(2, _VARINT) + _varint(nanos)
    return out


def compressed_image(stamp_ns: int, frame_id: str, data: bytes | memoryview, image_format: str) -> bytes:
    parts = [
        *_len(1, _timestamp(stamp_ns)),
        *_len(2, data),
        *_len(3, image_format.encode()),
        *_len(4, frame_id.encode()),
    ]
    return b"".join(parts)


def raw_image(
    stamp_ns: int, frame_id: str, width: int, height: int, encoding: str, step: int, data: memoryview
) -> bytes:
    """``data`` is taken as a buffer, so the pixels are copied once, into the message."""
    parts = [
        *_len(1, _timestamp(stamp_ns)),
        _key(2, _I32),
        width.to_bytes(4, "little"),
        _key(3, _I32),
        height.to_bytes(4, "little"),
        *_len(4, encoding.encode()),
        _key(5, _I32),
        step.to_bytes(4, "little"),
        *_len(6, data),
        *_len(7, frame_id.encode()),
    ]
    return b"".join(parts)


# ---------------------------------------------------------------------- reading back


class ProtobufError(ValueError):
    pass


def _read_varint(data: memoryview, pos: int) -> tuple[int, int]:
    n = shift = 0
    while True:
        if pos >= len(data) or shift > 63:
            raise ProtobufError("truncated varint")
        byte = data[pos]
        pos += 1
        n |= (byte & 0x7F) << shift
        shift += 7
        if not byte & 0x80:
            return n, pos


def _fields(data: memoryview) -> dict[int, Any]:
    """Field number -> last value (ints, or memoryviews for length-delimited fields)."""
    out: dict[int, Any] = {}
    pos = 0
    while pos < len(data):
        key, pos = _read_varint(data, pos)
        number, wire = key >> 3, key & 7
        if wire == _VARINT:
            out[number], pos = _read_varint(data, pos)
        elif wire == _I64:
            out[number], pos = int.from_bytes(data[pos : pos + 8], "little"), pos + 8
        elif wire == _I32:
            out[number], pos = int.from_bytes(data[pos : pos + 4], "little"), pos + 4
        elif wire == _LEN:
            size, pos = _read_varint(data, pos)
            out[number], pos = data[pos : pos + size], pos + size
        else:
            raise ProtobufError(f"unsupported wire type {wire}")
        if pos > len(data):
            raise ProtobufError("field runs past the end of the message")
    return out


@dataclass(frozen=True)
class DecodedImage:
    stamp_ns: int
    frame_id: str
    data: bytes
    image_format: str  # "jpeg"/"png" for a compressed image, else "raw"
    encoding: str = ""  # raw only: mono8, bgr8
    width: int = 0
    height: int = 0
    step: int = 0


def decode_image(schema_name: str, message: bytes) -> DecodedImage:
    if schema_name not in _FIELDS:
        raise ProtobufError(f"not an image schema: {schema_name}")
    f = _fields(memoryview(message))
    numbers = {name: number for name, number, _ in _FIELDS[schema_name]}
    ts = _fields(f.get(1, memoryview(b"")))
    seconds = ts.get(1, 0)
    if seconds >= 1 << 63:
        seconds -= 1 << 64
    stamp_ns = seconds * 1_000_000_000 + ts.get(2, 0)

    def text(name: str) -> str:
        return bytes(f.get(numbers[name], b"")).decode()

    data = bytes(f.get(numbers["data"], b""))
    if schema_name == COMPRESSED_IMAGE:
        return DecodedImage(stamp_ns, text("frame_id"), data, text("format"))
    return DecodedImage(
        stamp_ns,
        text("frame_id"),
        data,
        "raw",
        text("encoding"),
        int(f.get(numbers["width"], 0)),
        int(f.get(numbers["height"], 0)),
        int(f.get(numbers["step"], 0)),
    )


# ---------------------------------------------------------------------- the schema


def _field_descriptor(name: str, number: int, kind: int, type_name: str = "") -> bytes:
    parts = [*_len(1, name.encode()), _key(3, _VARINT), _varint(number)]
    parts += [_key(4, _VARINT), _varint(_OPTIONAL), _key(5, _VARINT), _varint(kind)]
    if type_name:
        parts += _len(6, type_name.encode())
    parts += _len(10, _json_name(name).encode())
    return b"".join(parts)


def _json_name(name: str) -> str:
    head, *rest = name.split("_")
    return head + "".join(w.capitalize() for w in rest)


def _file(
    name: str, package: str, message: str, fields: tuple[tuple[str, int, int], ...], deps: list[str]
) -> bytes:
    body = [*_len(1, message.encode())]
    for field_name, number, kind in fields:
        type_name = ".google.protobuf.Timestamp" if kind == _MESSAGE else ""
        body += _len(2, _field_descriptor(field_name, number, kind, type_name))
    parts = [*_len(1, name.encode()), *_len(2, package.encode())]
    for dep in deps:
        parts += _len(3, dep.encode())
    parts += _len(4, b"".join(body))
    parts += _len(12, b"proto3")
    return b"".join(parts)


def schema_data(schema_name: str) -> bytes:
    """The serialized ``google.protobuf.FileDescriptorSet`` for one of the image messages."""
    timestamp = _file(
        "google/protobuf/timestamp.proto", "google.protobuf", "Timestamp", _TIMESTAMP_FIELDS, []
    )
    message = schema_name.split(".")[1]
    own = _file(
        f"foxglove/{message}.proto",
        "foxglove",
        message,
        _FIELDS[schema_name],
        ["google/protobuf/timestamp.proto"],
    )
    return b"".join([*_len(1, timestamp), *_len(1, own)])
