"""TensorBoard scalar event files through tensorboardX: a synchronous writer and a verifying reader.

An event file ``events.out.tfevents.<time>.<host>`` is a sequence of TFRecords (TFRecord format,
https://www.tensorflow.org/tutorials/load_data/tfrecord): ``uint64 length``, ``uint32 masked
CRC-32C of length``, ``data``, ``uint32 masked CRC-32C of data``, little-endian. Each record is a
protobuf ``Event`` (``tensorflow/core/util/event.proto``); the first is ``file_version:
"brain.Event:2"``, then one Event per scalar, a ``Summary.Value{tag, simple_value}``. An Event
with ``SessionLog { status: START }`` marks the start of a session: TensorBoard drops the run's
points logged earlier (in this or earlier files) at steps >= that event's step, as after a restart
from a checkpoint.

tensorboardX supplies the framing and checksums (``tensorboardX.RecordWriter``,
``tensorboardX.record_writer.masked_crc32c``) and the protobuf messages (``tensorboardX.proto``).
Its ``SummaryWriter`` is not used: it names a file by the second and the host only, so a second
writer in the same directory and second reopens (truncates) the first one's file, and it writes
from a background queue that ``flush()`` does not drain, so a reader (or a killed process) can
miss points that were logged.
"""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Iterator
from pathlib import Path

from tensorboardX import RecordWriter
from tensorboardX.proto.event_pb2 import Event, SessionLog
from tensorboardX.proto.summary_pb2 import Summary
from tensorboardX.record_writer import masked_crc32c

FILE_VERSION = "brain.Event:2"


class EventWriter:
    """Writes scalars to a new event file in ``directory``, synchronously.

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
        self.path.touch(exist_ok=False)  # RecordWriter opens with "wb": never reuse a name
        self._records = RecordWriter(str(self.path))
        self._write(Event(wall_time=time.time(), file_version=FILE_VERSION))
        self.flush()

    def _write(self, event: Event) -> None:
        self._records.write(event.SerializeToString())

    def scalars(
        self,
        step: int,
        values: dict[str, float],
        wall_time: float | None = None,
        flush: bool = True,
    ) -> None:
        """One Event per value, tagged by its key (NaN and inf are written as they are); the file
        is flushed to disk (fsync) afterwards unless ``flush`` is False."""
        for tag, value in values.items():
            summary = Summary(value=[Summary.Value(tag=tag, simple_value=float(value))])
            wall = time.time() if wall_time is None else wall_time
            self._write(Event(wall_time=wall, step=step, summary=summary))
        if flush:
            self.flush()

    def session_start(self, step: int, wall_time: float | None = None) -> None:
        """Writes SessionLog START at ``step``: readers drop earlier points at steps >= step."""
        wall = time.time() if wall_time is None else wall_time
        start = SessionLog(status=SessionLog.START)
        self._write(Event(wall_time=wall, step=step, session_log=start))
        self.flush()

    def flush(self) -> None:
        self._records.flush()

    def close(self) -> None:
        self._records.close()

    def __enter__(self) -> EventWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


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
                event = Event.FromString(record)
            except Exception as err:  # google.protobuf.message.DecodeError
                raise ValueError(f"{file}: record {index}: malformed Event ({err})") from err
            if event.HasField("session_log") and event.session_log.status == SessionLog.START:
                out = {t: [p for p in pts if p[0] < event.step] for t, pts in out.items()}
            for value in event.summary.value:
                if value.WhichOneof("value") == "simple_value":
                    out.setdefault(value.tag, []).append((event.step, value.simple_value))
    return out
