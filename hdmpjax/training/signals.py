"""Stopping a run cleanly: SIGTERM / SIGINT (a scheduler's pre-emption, Ctrl-C) are noted by
``Stop``'s handlers, the training loop finishes the chunk in flight, checkpoints it and raises
``Interrupted``, whose exit code follows the shell's 128 + signal convention (143, 130)."""

from __future__ import annotations

import signal
import sys
import threading
from pathlib import Path


class Interrupted(RuntimeError):
    """SIGTERM or SIGINT arrived: the chunk in flight was finished and checkpointed (``step``
    iterations of agent ``name``). ``exit_code`` is 128 + the signal's number (143, 130)."""

    def __init__(self, signum: int, name: str, step: int, directory: Path | None):
        self.signum, self.step = signum, step
        self.exit_code = 128 + signum
        where = f"checkpoint {directory / str(step)}" if directory and step else "no new checkpoint"
        super().__init__(
            f"stopped by {signal.Signals(signum).name} after iteration {step} of agent {name} "
            f"({where})"
        )


class Stop:
    """SIGTERM / SIGINT handlers that only note the signal, so that ``train_chunks`` finishes
    the chunk in flight, saves it and raises ``Interrupted`` at the next ``check``. A second
    SIGINT stops at once (KeyboardInterrupt). ``hdmpjax train`` installs them for the whole
    process (a signal during an agent's evaluation then stops before the next agent); called
    as a library, ``train_chunks`` installs them for its own duration (main thread only)."""

    _instance: Stop | None = None

    def __init__(self):
        self.signum: int | None = None
        self.previous: dict = {}

    @classmethod
    def install(cls) -> Stop:
        if cls._instance is None:
            cls._instance = stop = cls()
            if threading.current_thread() is threading.main_thread():
                for signum in (signal.SIGTERM, signal.SIGINT):
                    stop.previous[signum] = signal.signal(signum, stop._note)
        return cls._instance

    def uninstall(self) -> None:
        """Puts the previous handlers back (a library caller's, e.g. pytest's)."""
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        self.previous.clear()
        if Stop._instance is self:
            Stop._instance = None

    def _note(self, signum, frame) -> None:
        if self.signum == signal.SIGINT and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.signum = signum
        print(
            f"\n{signal.Signals(signum).name} received: finishing the chunk in flight and saving "
            "a checkpoint",
            file=sys.stderr,
            flush=True,
        )

    def check(self, name: str, step: int, directory: Path | None) -> None:
        if self.signum is not None:
            raise Interrupted(self.signum, name, step, directory)
