"""The demonstration a DMP is fitted to: a validated container (its files: `files`).

Host-side NumPy and SciPy only. Errors are `DemoError`s naming the file (when read from one) and
the field, column, row or line at fault."""

from __future__ import annotations

import dataclasses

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
