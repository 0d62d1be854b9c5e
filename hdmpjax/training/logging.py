"""Host-side metric sinks: CSV rows and progress lines (takes device_get'd values only)."""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path

import numpy as np


class CSVLog:
    """Appends one row per (iteration, agent, seed) to ``metrics.csv``."""

    def __init__(self, path: Path):
        self.path = path
        self._fields: list[str] | None = None
        if path.exists():
            with path.open() as fh:
                self._fields = next(csv.reader(fh), None)

    def drop_after(self, agent: str, iteration: int) -> None:
        """Removes ``agent``'s rows from ``iteration`` on (written after the last checkpoint)."""
        if not self.path.exists():
            return
        with self.path.open() as fh:
            rows = list(csv.reader(fh))
        keep = [r for r in rows[1:] if not (r[1] == agent and int(r[0]) >= iteration)]
        with self.path.open("w", newline="") as fh:
            csv.writer(fh).writerows([rows[0], *keep])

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
        metrics = {n: metrics.get(n, nan) for n in names}
        with self.path.open("a", newline="") as fh:
            writer = csv.writer(fh)
            if new:
                writer.writerow(self._fields)
            for i in range(iterations):
                for s in range(seeds):
                    values = [f"{float(metrics[n][s, i]):.6g}" for n in names]
                    writer.writerow([first_iteration + i, agent, s, *values])


class Progress:
    """One line per chunk: iteration, elapsed, ETA and the key metrics (plain text, CI-safe)."""

    def __init__(self, total: int, label: str):
        self.total, self.label, self.start = total, label, time.time()

    def update(self, done: int, metrics: dict[str, float]) -> None:
        elapsed = time.time() - self.start
        eta = elapsed / max(done, 1) * (self.total - done)
        shown = " ".join(f"{k}={v:.4g}" for k, v in metrics.items())
        print(
            f"[{self.label}] it {done}/{self.total} {elapsed:.0f}s eta {eta:.0f}s {shown}",
            file=sys.stderr,
            flush=True,
        )
