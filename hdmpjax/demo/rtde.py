"""UR RTDE recordings: import a TCP trajectory as a `Demonstration`, export one to stream back.

UR's RTDE data recorder writes one row per controller cycle (125 Hz on CB3, 500 Hz on e-Series)
with a ``timestamp`` column [s] and ``actual_TCP_pose_0 .. _5``: the TCP position [m] in the
robot's base frame and its rotation as an axis-angle vector ``r = theta * u`` [rad]. Columns are
space- or comma-separated (the recorder's default is a space). Other columns are ignored, except
an optional gripper column that you name (values in [0, 1], 0 open).

Rotation conversion (unit quaternion ``(w, x, y, z)``), by ``scipy.spatial.transform.Rotation``:

    q = (cos(theta / 2), sin(theta / 2) u),     r = 2 atan2(|v|, w) v / |v|   (w >= 0)
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from hdmpjax.demo.demonstration import DemoError, Demonstration, from_arrays
from hdmpjax.demo.files import check_finite, file_errors, read_text

TIME_COLUMN = "timestamp"
POSE_COLUMNS = tuple(f"actual_TCP_pose_{i}" for i in range(6))


def rotvec_to_quat(r: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angle vectors to (..., 4) unit quaternions (w, x, y, z), w = cos(theta / 2)
    (``scipy.spatial.transform.Rotation.from_rotvec``)."""
    r = np.asarray(r, np.float64)
    if r.size == 0:
        return np.zeros((*r.shape[:-1], 4))
    q = Rotation.from_rotvec(r.reshape(-1, 3)).as_quat(scalar_first=True)
    return q.reshape(*r.shape[:-1], 4)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (w, x, y, z), normalised here, to (..., 3) axis-angle vectors with
    angle in [0, pi] (``scipy.spatial.transform.Rotation.as_rotvec``)."""
    q = np.asarray(q, np.float64)
    if q.size == 0:
        return np.zeros((*q.shape[:-1], 3))
    r = Rotation.from_quat(q.reshape(-1, 4), scalar_first=True).as_rotvec()
    return r.reshape(*q.shape[:-1], 3)


def _read_rows(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header and the (line number, cells) of each non-blank line after it."""
    lines = [(n, line) for n, line in enumerate(read_text(path).splitlines(), 1) if line.strip()]
    delimiter = "," if "," in lines[0][1] else None
    split = (lambda s: next(csv.reader([s]), [])) if delimiter else str.split
    try:
        header = [h.strip() for h in split(lines[0][1])]
        return header, [(n, split(line)) for n, line in lines[1:]]
    except csv.Error as e:
        raise DemoError(f"{path}: not a readable CSV file ({e})") from None


def is_rtde_csv(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a readable .csv text file whose first line names ``actual_TCP_pose_0``.

    Never raises: an unreadable file is not an RTDE recording (`load_demo` then names the fault).
    """
    path = Path(path)
    if path.suffix.lower() != ".csv" or not path.is_file():
        return False
    try:
        first = read_text(path).lstrip().splitlines()[0]
    except DemoError:
        return False
    return POSE_COLUMNS[0] in first


def load_rtde_csv(
    path: str | os.PathLike, gripper_column: str | None = None, rate_hz: float | None = 125.0
) -> Demonstration:
    """Reads an RTDE recording; returns a validated demonstration resampled to ``rate_hz``.

    Raises:
      DemoError: naming the file: a missing, empty or non-text file, a missing column (named), a
        non-numeric or non-finite cell (column and line named), or anything `validate` rejects
        (too few samples, non-monotonic time, jumps of metres...).
    """
    path = Path(path)
    if not path.is_file():
        raise DemoError(f"{path}: no such file")
    header, rows = _read_rows(path)
    wanted = (TIME_COLUMN, *POSE_COLUMNS) + ((gripper_column,) if gripper_column else ())
    missing = [c for c in wanted if c not in header]
    if missing:
        raise DemoError(
            f"{path}: missing RTDE column(s) {missing}; an RTDE TCP recording has "
            f"{TIME_COLUMN!r} and {POSE_COLUMNS[0]!r}..{POSE_COLUMNS[-1]!r}; "
            f"columns found: {header}"
        )
    index = [header.index(c) for c in wanted]
    values = np.empty((len(rows), len(index)))
    for r, (line, row) in enumerate(rows):
        if len(row) != len(header):
            raise DemoError(f"{path}: line {line} has {len(row)} cells, the header {len(header)}")
        try:
            values[r] = [float(row[i]) for i in index]
        except ValueError as err:
            raise DemoError(f"{path}: line {line}: non-numeric value ({err})") from None
    check_finite(path, values, list(wanted), [line for line, _ in rows])
    time = values[:, 0] - values[0, 0] if len(values) else values[:, 0]
    pose = values[:, 1:7]
    gripper = values[:, 7] if gripper_column else None
    with file_errors(path):
        demo = from_arrays(time, pose[:, :3], rotvec_to_quat(pose[:, 3:]), gripper)
        return demo.resample(rate_hz) if rate_hz else demo


def save_rtde_csv(demo: Demonstration, path: str | os.PathLike, gripper_column: str = "gripper"):
    """Writes ``demo`` in the RTDE recorder's columns (space-separated), e.g. to stream with servoL.

    The demonstration needs 3-D positions and an orientation.
    """
    if demo.num_dims != 3 or demo.orientation is None:
        raise DemoError("an RTDE pose needs 3-D positions and an orientation (quaternions)")
    rotvec = quat_to_rotvec(demo.orientation)
    columns = [TIME_COLUMN, *POSE_COLUMNS]
    data = [demo.time[:, None], demo.position, rotvec]
    if demo.gripper is not None:
        columns.append(gripper_column)
        data.append(demo.gripper[:, None])
    table = np.concatenate(data, axis=1)
    with Path(path).open("w") as fh:
        fh.write(" ".join(columns) + "\n")
        for row in table:
            fh.write(" ".join(repr(float(v)) for v in row) + "\n")
