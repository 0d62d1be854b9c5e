"""Host-side metric sinks: CSV rows, TensorBoard event files and progress lines.

They take device_get'd values only.
"""

from __future__ import annotations

import csv
import io
import sys
import time
from pathlib import Path

import numpy as np

from hdmpjax.training import rundir
from hdmpjax.training.tensorboard import EventWriter


class CSVLog:
    """Appends one row per (iteration, agent, seed) to ``metrics.csv``, and the same values to
    TensorBoard event files beside it, one TensorBoard run per agent and seed.

    The events go to ``<run dir>/tensorboard/<agent>/seed<s>/`` (``tensorboard --logdir
    RUN/tensorboard``; written through tensorboardX, TensorBoard itself is not needed;
    ``tensorboard.read_scalars`` reads them), tagged by the metric keys, with the iteration as
    step. Each process adds new event files, which begin with a session start at the first
    iteration they log, so TensorBoard drops the points a killed process logged after its last
    checkpoint (as ``drop_after`` does for the CSV) and merges the rest.
    """

    def __init__(self, path: Path, tensorboard: bool = True):
        self.path = path
        self.tensorboard_dir = path.parent / "tensorboard" if tensorboard else None
        self._writers: dict[tuple[str, int], EventWriter] = {}
        self._fields: list[str] | None = None
        if path.exists():
            with path.open() as fh:
                self._fields = next(csv.reader(fh), None)

    def drop_after(self, agent: str, iteration: int) -> None:
        """Removes ``agent``'s rows from ``iteration`` on (written after the last checkpoint)."""
        for (name, _), writer in self._writers.items():
            if name == agent:
                writer.session_start(iteration)
        if not self.path.exists():
            return
        with self.path.open() as fh:
            rows = list(csv.reader(fh))
        keep = [r for r in rows[1:] if not (r[1] == agent and int(r[0]) >= iteration)]
        rundir.atomic_write(self.path, lambda fh: csv.writer(fh).writerows([rows[0], *keep]))

    def write(self, agent: str, first_iteration: int, metrics: dict[str, np.ndarray]) -> None:
        """``metrics`` leaves have shape (seeds, iterations)."""
        new = self._fields is None
        if new:
            self._fields = ["iteration", "agent", "seed", *sorted(metrics)]
        names = self._fields[3:]
        extra = set(metrics) - set(names)
        if extra:
            raise ValueError(f"metrics {sorted(extra)} are not columns of {self.path}")
        seeds, iterations = np.shape(next(iter(metrics.values())))
        nan = np.full((seeds, iterations), np.nan)
        given = sorted(metrics)
        metrics = {n: metrics.get(n, nan) for n in names}
        text = io.StringIO()
        writer = csv.writer(text)
        if new:
            writer.writerow(self._fields)
        for i in range(iterations):
            for s in range(seeds):
                values = [f"{float(metrics[n][s, i]):.6g}" for n in names]
                writer.writerow([first_iteration + i, agent, s, *values])
        before = ""
        if self.path.exists() and not new:
            with self.path.open(newline="") as fh:
                before = fh.read()
        # the whole file is rewritten through a temporary name: a crash or a full disk keeps
        # the previous rows, never half a row (the file is a few rows per iteration and seed)
        rundir.atomic_write(self.path, lambda fh: fh.write(before + text.getvalue()))
        if self.tensorboard_dir is None:
            return
        for s in range(seeds):
            events = self._writer(agent, s, first_iteration)
            for i in range(iterations):
                values = {n: float(metrics[n][s, i]) for n in given}
                events.scalars(first_iteration + i, values, flush=False)
            events.flush()  # one fsync per seed and chunk

    def _writer(self, agent: str, seed: int, first_iteration: int) -> EventWriter:
        if (agent, seed) not in self._writers:
            assert self.tensorboard_dir is not None
            writer = EventWriter(self.tensorboard_dir / agent / f"seed{seed}")
            writer.session_start(first_iteration)
            self._writers[agent, seed] = writer
        return self._writers[agent, seed]

    def close(self) -> None:
        """Closes the event files (each is flushed to disk after every write: optional)."""
        for writer in self._writers.values():
            writer.close()
        self._writers.clear()


class Progress:
    """Iteration, elapsed time, ETA and the key metrics after every chunk: a bar redrawn in place
    on a terminal, one plain line per chunk otherwise (CI logs, files)."""

    def __init__(self, total: int, label: str, stream=None, width: int = 24):
        self.total, self.label, self.start = total, label, time.time()
        self.stream = sys.stderr if stream is None else stream
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.width = width

    def line(self, done: int, metrics: dict[str, float]) -> str:
        elapsed = time.time() - self.start
        eta = elapsed / max(done, 1) * (self.total - done)
        shown = " ".join(f"{k}={v:.4g}" for k, v in metrics.items())
        text = f"it {done}/{self.total} {elapsed:.0f}s eta {eta:.0f}s {shown}"
        if not self.tty:
            return f"[{self.label}] {text}"
        filled = round(self.width * min(done / max(self.total, 1), 1.0))
        return f"[{self.label}] |{'#' * filled}{'.' * (self.width - filled)}| {text}"

    def update(self, done: int, metrics: dict[str, float]) -> None:
        text = self.line(done, metrics)
        if self.tty:
            end = "\n" if done >= self.total else ""
            self.stream.write(f"\r\033[K{text}{end}")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
