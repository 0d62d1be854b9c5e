"""TensorBoard event files through tensorboardX: CRC-32C, golden bytes, round trip, corruption,
CSVLog."""

import csv
import math
import struct

import numpy as np
import pytest
from tensorboardX.crc32c import crc32c
from tensorboardX.record_writer import masked_crc32c

from hdmpjax.training.logging import CSVLog
from hdmpjax.training.tensorboard import EventWriter, read_records, read_scalars


def test_crc32c_known_vectors():
    assert crc32c(b"123456789") == 0xE3069283  # the CRC catalogue's check value for CRC-32C
    assert crc32c(b"") == 0
    assert crc32c(bytes(32)) == 0x8A9136AA  # RFC 3720 (iSCSI) B.4: 32 bytes of zeros
    assert crc32c(bytes(range(32))) == 0x46DD794E  # RFC 3720 B.4: ascending 0..31
    assert masked_crc32c(b"123456789") == 0xC78AB0E5  # tensorboard's own masked_crc32c


def test_events_match_protobuf_serialisation(tmp_path):
    """Golden bytes from ``event_pb2.Event(...).SerializeToString()`` of tensorboard 2.22."""
    with EventWriter(tmp_path) as writer:
        writer.scalars(7, {"loss": 0.5}, wall_time=1.5)
        writer.session_start(5, wall_time=2.0)
    records = list(read_records(writer.path))
    assert records[0][-15:] == bytes.fromhex("1a0d627261696e2e4576656e743a32")  # file_version
    assert records[1] == bytes.fromhex("09000000000000f83f10072a0d0a0b0a046c6f7373150000003f")
    assert records[2] == bytes.fromhex("09000000000000004010053a020801")  # SessionLog START


def _write_three(directory):
    with EventWriter(directory) as writer:
        for step in range(3):
            writer.scalars(step * 10, {"loss": 1.0 / (step + 1), "return": -0.1 * step})
        writer.scalars(30, {"loss": math.nan, "return": -math.inf})
    return writer.path


def test_scalars_round_trip(tmp_path):
    path = _write_three(tmp_path)
    assert path.parent == tmp_path and path.name.startswith("events.out.tfevents.")
    data = read_scalars(path)
    assert sorted(data) == ["loss", "return"]
    assert [s for s, _ in data["loss"]] == [0, 10, 20, 30]
    want = np.float32([1.0, 0.5, 1.0 / 3.0])
    np.testing.assert_array_equal(np.float32([v for _, v in data["loss"][:3]]), want)
    returns = np.float32([v for _, v in data["return"][:3]])
    np.testing.assert_array_equal(returns, np.float32([0.0, -0.1, -0.2]))
    assert math.isnan(data["loss"][3][1]) and data["return"][3][1] == -math.inf
    merged = read_scalars(tmp_path)  # a directory merges its event files (here only one)
    assert merged["return"] == data["return"] and merged["loss"][:3] == data["loss"][:3]


def test_truncated_file_and_flipped_byte_raise(tmp_path):
    path = _write_three(tmp_path)
    blob = path.read_bytes()
    first = 12 + struct.unpack("<Q", blob[:8])[0] + 4  # size of record 0 (file_version)
    path.write_bytes(blob[:-3])
    with pytest.raises(ValueError, match=r"tfevents.*record 8: truncated data"):
        read_scalars(path)
    path.write_bytes(blob[: first + 5])
    with pytest.raises(ValueError, match=r"record 1: truncated header"):
        read_scalars(path)
    flipped = bytearray(blob)
    flipped[first + 20] ^= 0x01  # inside record 1's data
    path.write_bytes(bytes(flipped))
    with pytest.raises(ValueError, match=rf"{path.name}: record 1: data CRC mismatch"):
        read_scalars(path)
    flipped = bytearray(blob)
    flipped[first + 1] ^= 0x80  # record 1's length
    path.write_bytes(bytes(flipped))
    with pytest.raises(ValueError, match=r"record 1: length CRC mismatch"):
        read_scalars(path)


def test_csvlog_writes_csv_and_event_files_with_the_same_values(tmp_path):
    log = CSVLog(tmp_path / "metrics.csv")
    rng = np.random.default_rng(0)
    chunks = [{"a": rng.normal(size=(2, 3)), "b": rng.normal(size=(2, 3))} for _ in range(2)]
    for k, metrics in enumerate(chunks):
        log.write("hrl", 3 * k, metrics)
    log.close()
    rows = list(csv.DictReader((tmp_path / "metrics.csv").open()))
    assert len(rows) == 2 * 3 * 2
    for seed in range(2):
        runs = list(
            (tmp_path / "tensorboard" / "hrl" / f"seed{seed}").glob("events.out.tfevents.*")
        )
        assert len(runs) == 1
        data = read_scalars(runs[0])
        assert sorted(data) == ["a", "b"]
        for key in ("a", "b"):
            assert [s for s, _ in data[key]] == list(range(6))
            events = np.float32([v for _, v in data[key]])
            want = np.concatenate([c[key][seed] for c in chunks]).astype(np.float32)
            np.testing.assert_array_equal(events, want)
            csv_values = [float(r[key]) for r in rows if r["seed"] == str(seed)]
            np.testing.assert_allclose(events, csv_values, rtol=1e-5)  # the CSV keeps 6 digits


def test_resume_appends_an_event_file_that_replaces_the_dropped_steps(tmp_path):
    """A killed run logged iterations 0..3 but checkpointed at 2: the resumed one rewrites 2..3."""
    first = CSVLog(tmp_path / "metrics.csv")
    first.write("hrl", 0, {"a": np.float64([[0.0, 1.0, 2.0, 3.0]])})
    resumed = CSVLog(tmp_path / "metrics.csv")
    resumed.drop_after("hrl", 2)
    resumed.write("hrl", 2, {"a": np.float64([[20.0, 30.0]])})
    run = tmp_path / "tensorboard" / "hrl" / "seed0"
    files = sorted(run.glob("events.out.tfevents.*"))  # TensorBoard reads them in name order
    assert files == [first._writers["hrl", 0].path, resumed._writers["hrl", 0].path]
    assert read_scalars(files[0])["a"][2:] == [(2, 2.0), (3, 3.0)]
    assert read_scalars(run) == {"a": [(0, 0.0), (1, 1.0), (2, 20.0), (3, 30.0)]}
    rows = list(csv.DictReader((tmp_path / "metrics.csv").open()))
    assert [float(r["a"]) for r in rows] == [0.0, 1.0, 20.0, 30.0]
