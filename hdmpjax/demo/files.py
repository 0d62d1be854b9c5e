"""A demonstration's files: CSV (a header row t, x[, y[, z]][, qw, qx, qy, qz][, gripper]) and
NPZ (keys time, position[, orientation][, gripper]), read into a validated `Demonstration` and
written from one.

Host-side NumPy only. Errors are `DemoError`s naming the file and the column, key, row or line
at fault."""

from __future__ import annotations

import contextlib
import csv
import io
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from hdmpjax.demo.demonstration import (
    CSV_COLUMNS,
    NPZ_KEYS,
    POSITION_COLUMNS,
    QUAT_COLUMNS,
    DemoError,
    Demonstration,
    from_arrays,
    nonfinite_name,
    validate,
)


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


def check_finite(path: Path, table: np.ndarray, columns: list[str], lines: list[int]) -> None:
    """``DemoError`` naming the column, row and file line of the first NaN / inf of ``table``
    (rows x columns, ``lines[row]`` the row's line in the file)."""
    bad = np.argwhere(~np.isfinite(table))
    if len(bad):
        row, c = (int(i) for i in bad[0])
        raise DemoError(
            f"{path}: column {columns[c]!r} is not finite ({nonfinite_name(table[row, c])}) "
            f"at row {row} (line {lines[row]})"
        )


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
    check_finite(path, table, header, [lineno for lineno, _ in lines])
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
