"""The demonstration a DMP is fitted to: a validated container and its CSV / NPZ files.

Host-side NumPy and SciPy only. Errors are `DemoError`s naming the file (when read from one) and
the field, column, row or line at fault."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

MIN_SAMPLES = 5  # fewest samples a demonstration may have (finite differences need a few)
MAX_JUMP_M = 0.5  # largest step (m) between consecutive positions; more suggests mm or cm
POSITION_COLUMNS = ("x", "y", "z")
QUAT_COLUMNS = ("qw", "qx", "qy", "qz")
CSV_COLUMNS = ("t", *POSITION_COLUMNS, *QUAT_COLUMNS, "gripper")
NPZ_KEYS = ("time", "position", "orientation", "gripper")
FIELD_COLUMNS = {"position": POSITION_COLUMNS, "orientation": QUAT_COLUMNS}


class DemoError(ValueError):
    """A demonstration file or array is unusable; the message names the problem."""


@dataclasses.dataclass(frozen=True)
class Demonstration:
    """One demonstrated trajectory. Build it with `from_arrays` or `load_demo` (they validate)."""

    time: np.ndarray  # (T,) seconds, strictly increasing
    position: np.ndarray  # (T, D) float64, D in 1..3 (x, y, z in metres)
    orientation: np.ndarray | None = None  # (T, 4) unit quaternions (w, x, y, z), sign-continuous
    gripper: np.ndarray | None = None  # (T,) in [0, 1]: 0 = open, 1 = closed

    @property
    def num_samples(self) -> int:
        """T, the number of samples."""
        return int(self.time.shape[0])

    @property
    def num_dims(self) -> int:
        """D, the number of position dimensions."""
        return int(self.position.shape[1])

    @property
    def duration(self) -> float:
        """t_end - t0 in seconds."""
        return float(self.time[-1] - self.time[0])

    @property
    def dt(self) -> float:
        """Mean time step in seconds."""
        return self.duration / (self.num_samples - 1)

    def resample(self, rate_hz: float) -> Demonstration:
        """Resamples onto n = round(duration * rate_hz) + 1 uniform points from t0 to t_end.

        Both ends are kept exactly; the step is duration / (n - 1), i.e. 1 / rate_hz when the
        duration is a multiple of it. Position and gripper are interpolated linearly, quaternions
        by slerp. Returns a new validated Demonstration.
        """
        if not np.isfinite(rate_hz) or rate_hz <= 0:
            raise DemoError(f"resample: rate_hz must be positive, got {rate_hz}")
        n = max(int(round(self.duration * rate_hz)), MIN_SAMPLES - 1) + 1
        t = np.linspace(self.time[0], self.time[-1], n)
        pos = np.stack([np.interp(t, self.time, p) for p in self.position.T], axis=1)
        grip = None if self.gripper is None else np.interp(t, self.time, self.gripper)
        quat = None if self.orientation is None else _slerp(self.time, self.orientation, t)
        return from_arrays(t, pos, quat, grip)


def _slerp(time: np.ndarray, quat: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Piecewise slerp (``scipy.spatial.transform.Slerp``) of unit quaternions (w, x, y, z) given
    at ``time``, evaluated at times t in [time[0], time[-1]]; each result keeps the sign of the
    sample it starts from."""
    rotations = Rotation.from_quat(quat, scalar_first=True)
    return Slerp(time, rotations)(t).as_quat(scalar_first=True)


@contextlib.contextmanager
def file_errors(path: Path):
    """Prefixes the message of a DemoError raised inside the block with ``{path}: ``."""
    try:
        yield
    except DemoError as err:
        if str(err).startswith(f"{path}: "):
            raise
        raise DemoError(f"{path}: {err}") from None


def read_text(path: Path) -> str:
    """The text of a UTF-8 file (a byte-order mark is dropped).

    Raises:
        DemoError: Naming the file when it cannot be read, is empty (or only blank lines), or is
            not text (bytes that are not UTF-8, or NUL bytes).
    """
    try:
        data = path.read_bytes()
    except OSError as err:
        raise DemoError(f"{path}: cannot read the file ({err.strerror or err})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise DemoError(
            f"{path}: not a text CSV file (byte 0x{data[err.start]:02x} at offset {err.start} "
            "is not UTF-8)"
        ) from None
    if "\x00" in text:
        raise DemoError(f"{path}: not a text CSV file (it contains NUL bytes)")
    if not text.strip():
        raise DemoError(f"{path}: empty file")
    return text


def nonfinite_name(value: float) -> str:
    """'NaN', 'inf' or '-inf'."""
    return "NaN" if np.isnan(value) else f"{value}"


def _first_nonfinite(name: str, a: np.ndarray) -> None:
    """Raises DemoError naming the column and row of the first NaN / inf of field ``a``."""
    bad = ~np.isfinite(a.reshape(a.shape[0], -1))
    if not bad.any():
        return
    row, col = (int(i) for i in np.argwhere(bad)[0])
    value = a.reshape(a.shape[0], -1)[row, col]
    columns = FIELD_COLUMNS.get(name)
    where = f"{name}: column {columns[col]!r}" if columns else name
    raise DemoError(f"{where} is not finite ({nonfinite_name(value)}) at row {row}")


def _check(bad: np.ndarray, message: str, offset: int = 0) -> None:
    """Raises DemoError(message) with {row} = first flagged index + offset, if any is flagged."""
    if np.any(bad):
        raise DemoError(message.format(row=int(np.argmax(bad)) + offset))


def validate(demo: Demonstration) -> Demonstration:
    """Checks a demonstration and returns a clean copy.

    The copy has read-only float64 arrays, unit quaternions made sign-continuous
    (q_i -> -q_i whenever q_i . q_{i-1} < 0) and a 1-D position reshaped to (T, 1).

    Args:
        demo: The demonstration to check.

    Returns:
        The validated Demonstration.

    Rows in the messages count samples from 0.

    Raises:
        DemoError: On a shape mismatch, < MIN_SAMPLES samples, NaN / inf (column and row named),
            time not strictly increasing, a zero-norm quaternion, gripper outside [0, 1] or a
            jump > MAX_JUMP_M m.
    """
    time = np.array(demo.time, dtype=np.float64)  # copies, so the caller's arrays stay writable
    pos = np.array(demo.position, dtype=np.float64)
    pos = pos[:, None] if pos.ndim == 1 else pos
    if time.ndim != 1:
        raise DemoError(f"time: expected shape (T,), got {time.shape}")
    n = time.shape[0]
    if pos.ndim != 2 or pos.shape[0] != n or not 1 <= pos.shape[1] <= 3:
        raise DemoError(f"position: expected shape ({n}, D) with D in 1..3, got {pos.shape}")
    fields = {"time": time, "position": pos}
    for name, shape in (("orientation", (n, 4)), ("gripper", (n,))):
        if getattr(demo, name) is not None:
            fields[name] = np.array(getattr(demo, name), dtype=np.float64)
            if fields[name].shape != shape:
                raise DemoError(f"{name}: expected shape {shape}, got {fields[name].shape}")
    if n < MIN_SAMPLES:
        raise DemoError(
            f"too few samples: {n}; a demonstration needs at least MIN_SAMPLES = {MIN_SAMPLES}"
        )
    for name, a in fields.items():
        _first_nonfinite(name, a)
    steps = np.diff(time)
    _check(steps < 0, "time: decreasing timestamp at row {row}; it must strictly increase", 1)
    _check(steps == 0, "time: duplicated timestamp at row {row}; it must strictly increase", 1)
    jumps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    jump = f"position: jump > {MAX_JUMP_M} m at row {{row}}; units? positions must be metres"
    _check(jumps > MAX_JUMP_M, jump, 1)
    if "orientation" in fields:
        norm = np.linalg.norm(fields["orientation"], axis=1, keepdims=True)
        _check(norm[:, 0] < 1e-9, "orientation: zero-norm quaternion at row {row}")
        quat = fields["orientation"] / norm
        flips = np.where(np.sum(quat[1:] * quat[:-1], axis=1) < 0, -1.0, 1.0)
        fields["orientation"] = quat * np.concatenate([[1.0], np.cumprod(flips)])[:, None]
    if "gripper" in fields:
        grip = fields["gripper"]
        _check((grip < 0) | (grip > 1), "gripper: value at row {row} is outside [0, 1]")
    for a in fields.values():
        a.setflags(write=False)
    return Demonstration(**fields)


def from_arrays(
    time: np.ndarray,
    position: np.ndarray,
    orientation: np.ndarray | None = None,
    gripper: np.ndarray | None = None,
) -> Demonstration:
    """Builds and validates a Demonstration (see `validate`) from array-likes."""
    return validate(Demonstration(time, position, orientation, gripper))


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".npz"):
        raise DemoError(f"{path}: unknown suffix {path.suffix!r}; use .csv or .npz")
    return suffix


def _check_names(path: Path, names: list[str], valid: tuple[str, ...], what: str) -> None:
    """Rejects unknown or duplicated names and missing required ones (the first two of valid)."""
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise DemoError(f"{path}: unknown {what}(s) {unknown}; valid {what}s: {list(valid)}")
    if len(set(names)) != len(names):
        raise DemoError(f"{path}: duplicated {what} in {names}")
    missing = [n for n in valid[:2] if n not in names]
    if missing:
        raise DemoError(f"{path}: missing required {what} {missing[0]!r}")


def _parse_row(path: Path, lineno: int, header: list[str], row: list[str]) -> list[float]:
    if len(row) != len(header):
        raise DemoError(f"{path}: line {lineno} has {len(row)} cells, header has {len(header)}")
    values = []
    for name, cell in zip(header, row, strict=True):
        try:
            values.append(float(cell))
        except ValueError:
            raise DemoError(
                f"{path}: line {lineno}, column {name!r}: not a number: {cell!r}"
            ) from None
    return values


def _read_csv(path: Path) -> Demonstration:
    try:
        rows = list(csv.reader(io.StringIO(read_text(path), newline="")))
    except csv.Error as e:
        raise DemoError(f"{path}: not a readable CSV file ({e})") from None
    first = next((i for i, row in enumerate(rows) if any(cell.strip() for cell in row)), None)
    if first is None:
        raise DemoError(f"{path}: no header row (every cell is empty)")
    header = [c.strip() for c in rows[first]]
    _check_names(path, header, CSV_COLUMNS, "column")
    pos_cols = [c for c in POSITION_COLUMNS if c in header]
    if pos_cols != list(POSITION_COLUMNS[: len(pos_cols)]):
        raise DemoError(f"{path}: position columns {pos_cols} must be x, x,y or x,y,z")
    quat_cols = [c for c in QUAT_COLUMNS if c in header]
    if quat_cols and len(quat_cols) != 4:
        raise DemoError(f"{path}: orientation needs all of {list(QUAT_COLUMNS)}, got {quat_cols}")
    lines = [  # (line number, cells); a line number counts CSV records
        (lineno, row)
        for lineno, row in enumerate(rows[first + 1 :], start=first + 2)
        if any(cell.strip() for cell in row)  # skip blank lines
    ]
    data = [_parse_row(path, lineno, header, row) for lineno, row in lines]
    table = np.array(data, dtype=np.float64).reshape(len(data), len(header))
    bad = np.argwhere(~np.isfinite(table))
    if len(bad):
        row, c = (int(i) for i in bad[0])
        raise DemoError(
            f"{path}: column {header[c]!r} is not finite ({nonfinite_name(table[row, c])}) "
            f"at row {row} (line {lines[row][0]})"
        )
    col = dict(zip(header, table.T, strict=True))
    quat = np.stack([col[c] for c in QUAT_COLUMNS], axis=1) if quat_cols else None
    with file_errors(path):
        return from_arrays(
            col["t"], np.stack([col[c] for c in pos_cols], 1), quat, col.get("gripper")
        )


def _read_npz(path: Path) -> Demonstration:
    unreadable = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)
    unreadable += (NotImplementedError, RuntimeError, OverflowError, MemoryError)  # zip flags
    if path.stat().st_size == 0:
        raise DemoError(f"{path}: empty file")
    try:
        loaded = np.load(path, allow_pickle=False)
        if not isinstance(loaded, np.lib.npyio.NpzFile):  # a bare .npy array
            raise ValueError("a single array, not an archive of named arrays")
        with loaded as npz:
            arrays = {k: npz[k] for k in npz.files}
    except unreadable as e:  # random or damaged bytes: zip, CRC, header or decompression errors
        raise DemoError(f"{path}: not a readable .npz file ({type(e).__name__}: {e})") from None
    _check_names(path, list(arrays), NPZ_KEYS, "key")
    with file_errors(path):
        return from_arrays(**arrays)


def load_demo(path: str | os.PathLike) -> Demonstration:
    """Loads and validates a demonstration from a .csv or .npz file (chosen by suffix).

    Args:
        path: File to read. CSV: header row with columns t, x[, y[, z]][, qw, qx, qy, qz]
            [, gripper]. NPZ: keys time, position[, orientation][, gripper].

    Returns:
        The validated Demonstration.

    Raises:
        DemoError: Naming the file: on a missing, empty or non-text file, an unknown suffix,
            column or key, or invalid data (see `validate`).
    """
    path = Path(path)
    suffix = _suffix(path)
    if not path.is_file():
        raise DemoError(f"{path}: no such file")
    return _read_csv(path) if suffix == ".csv" else _read_npz(path)


def save_demo(demo: Demonstration, path: str | os.PathLike) -> None:
    """Validates `demo` and writes it to a .csv or .npz file (chosen by suffix)."""
    path = Path(path)
    suffix = _suffix(path)
    demo = validate(demo)
    if suffix == ".npz":
        np.savez_compressed(path, **{k: v for k, v in vars(demo).items() if v is not None})
        return
    cols = {"t": demo.time, **dict(zip(POSITION_COLUMNS, demo.position.T, strict=False))}
    if demo.orientation is not None:
        cols.update(zip(QUAT_COLUMNS, demo.orientation.T, strict=True))
    if demo.gripper is not None:
        cols["gripper"] = demo.gripper
    with path.open("w", newline="") as f:  # repr(float) is the shortest exact round trip
        rows = ([repr(float(v)) for v in row] for row in np.stack(list(cols.values()), axis=1))
        csv.writer(f).writerows([list(cols), *rows])
