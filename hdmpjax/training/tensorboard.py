"""Dependency-free TensorBoard scalar event files: a writer and a verifying reader.

An event file ``events.out.tfevents.<time>.<host>`` is a sequence of TFRecords (TFRecord format,
https://www.tensorflow.org/tutorials/load_data/tfrecord): ``uint64 length``, ``uint32 masked
CRC-32C of length``, ``data``, ``uint32 masked CRC-32C of data``, little-endian, with
``mask(c) = ((c >> 15) | (c << 17)) + 0xa282ead8 mod 2**32``. Each record is a protobuf ``Event``
(``tensorflow/core/util/event.proto``): ``double wall_time = 1; int64 step = 2; string
file_version = 3; Summary summary = 5; SessionLog session_log = 7``, with ``Summary { repeated
Value value = 1; }`` and ``Value { string tag = 1; float simple_value = 2; }``
(``tensorflow/core/framework/summary.proto``). The first record is ``file_version:
"brain.Event:2"``; then one Event per scalar. An Event with ``SessionLog { status = 1 }``,
``START = 1``, marks the start of a session: TensorBoard drops the run's points logged earlier
(in this or earlier files) at steps >= that event's step, as after a restart from a checkpoint.
"""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Iterator
from pathlib import Path

FILE_VERSION = "brain.Event:2"
_SESSION_START = 1
_u32 = struct.Struct("<I").pack


def _table_entry(c: int) -> int:
    for _ in range(8):
        c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
    return c


_TABLE = [_table_entry(n) for n in range(256)]


def crc32c(data: bytes) -> int:
    """CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), as TFRecord uses."""
    crc = 0xFFFFFFFF
    table = _TABLE
    for b in data:
        crc = table[(crc ^ b) & 0xFF] ^ (crc >> 8)
    return crc ^ 0xFFFFFFFF


def masked_crc32c(data: bytes) -> int:
    crc = crc32c(data)
    return (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def _varint(n: int) -> bytes:
    n &= (1 << 64) - 1  # int64 two's complement, as protobuf encodes negative int64
    out = bytearray()
    while n > 0x7F:
        out.append(n & 0x7F | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def _bytes_field(field: int, payload: bytes) -> bytes:
    return _varint(field << 3 | 2) + _varint(len(payload)) + payload


def _record(data: bytes) -> bytes:
    head = struct.pack("<Q", len(data))
    return head + _u32(masked_crc32c(head)) + data + _u32(masked_crc32c(data))


class EventWriter:
    """Writes scalars to a new event file in ``directory``; flushed after every call.

    The file name sorts after every event file already in ``directory`` (TensorBoard reads a
    run's files in name order), so a resumed run's file is read after the earlier ones.
    """

    def __init__(self, directory: str | Path):
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        stamps = [p.name.split(".")[3] for p in directory.glob("events.out.tfevents.*")]
        latest = max((int(s) for s in stamps if s.isdigit()), default=-1)
        stamp = max(int(time.time()), latest + 1)
        self.path = directory / f"events.out.tfevents.{stamp:010d}.{socket.gethostname()}"
        self._file = self.path.open("xb")
        self._write(time.time(), 0, _bytes_field(3, FILE_VERSION.encode()))
        self.flush()

    def _write(self, wall_time: float | None, step: int, body: bytes) -> None:
        wall_time = time.time() if wall_time is None else wall_time
        event = b"\x09" + struct.pack("<d", wall_time) + b"\x10" + _varint(step) + body
        self._file.write(_record(event))

    def scalars(self, step: int, values: dict[str, float], wall_time: float | None = None) -> None:
        """One Event per value, tagged by its key (NaN and inf are written as they are)."""
        for tag, value in values.items():
            item = _bytes_field(1, tag.encode()) + b"\x15" + struct.pack("<f", float(value))
            self._write(wall_time, step, _bytes_field(5, _bytes_field(1, item)))
        self.flush()

    def session_start(self, step: int, wall_time: float | None = None) -> None:
        """Writes SessionLog START at ``step``: readers drop earlier points at steps >= step."""
        self._write(wall_time, step, _bytes_field(7, b"\x08" + _varint(_SESSION_START)))
        self.flush()

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> EventWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _fields(buf: bytes) -> Iterator[tuple[int, int | bytes]]:
    """(field number, value) of a protobuf message: ints for varints, bytes otherwise."""
    pos = 0
    while pos < len(buf):
        key, pos = _read_varint(buf, pos)
        field, wire = key >> 3, key & 7
        if wire == 0:
            value, pos = _read_varint(buf, pos)
            yield field, value
            continue
        if wire == 2:
            size, pos = _read_varint(buf, pos)
        elif wire in (1, 5):
            size = 8 if wire == 1 else 4
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        if pos + size > len(buf):
            raise ValueError("protobuf field runs past the end of its message")
        yield field, buf[pos : pos + size]
        pos += size


def _read_varint(buf: bytes, pos: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        if pos >= len(buf):
            raise ValueError("protobuf varint runs past the end of its message")
        b = buf[pos]
        value |= (b & 0x7F) << shift
        pos, shift = pos + 1, shift + 7
        if not b & 0x80:
            return value, pos


def read_records(path: str | Path) -> Iterator[bytes]:
    """The TFRecord payloads of one file; ValueError on truncation or a CRC mismatch."""
    data = Path(path).read_bytes()
    pos = index = 0
    while pos < len(data):
        where = f"{path}: record {index}"
        if pos + 12 > len(data):
            raise ValueError(f"{where}: truncated header")
        header = data[pos : pos + 8]
        (size,) = struct.unpack("<Q", header)
        if struct.unpack("<I", data[pos + 8 : pos + 12])[0] != masked_crc32c(header):
            raise ValueError(f"{where}: length CRC mismatch")
        end = pos + 12 + size
        if end + 4 > len(data):
            raise ValueError(f"{where}: truncated data ({size} bytes announced)")
        payload = data[pos + 12 : end]
        if struct.unpack("<I", data[end : end + 4])[0] != masked_crc32c(payload):
            raise ValueError(f"{where}: data CRC mismatch")
        yield payload
        pos, index = end + 4, index + 1


def read_scalars(path: str | Path) -> dict[str, list[tuple[int, float]]]:
    """``{tag: [(step, simple_value), ...]}`` of an event file, or of every event file of a
    directory in name order (as TensorBoard merges a run), honouring SessionLog START restarts.
    """
    path = Path(path)
    files = sorted(p for p in path.iterdir() if "tfevents" in p.name) if path.is_dir() else [path]
    out: dict[str, list[tuple[int, float]]] = {}
    for file in files:
        for index, record in enumerate(read_records(file)):
            try:
                event = dict(_fields(record))
                step = int(event.get(2, 0))
                step = step - (1 << 64) if step >= 1 << 63 else step
                if 7 in event and dict(_fields(event[7])).get(1) == _SESSION_START:
                    out = {t: [p for p in pts if p[0] < step] for t, pts in out.items()}
                for field, value in _fields(event.get(5, b"")):
                    item = dict(_fields(value)) if field == 1 else {}
                    if 1 in item and 2 in item:
                        tag = item[1].decode()
                        out.setdefault(tag, []).append((step, struct.unpack("<f", item[2])[0]))
            except (ValueError, TypeError, UnicodeDecodeError, struct.error) as err:
                raise ValueError(f"{file}: record {index}: malformed Event ({err})") from err
    return out
