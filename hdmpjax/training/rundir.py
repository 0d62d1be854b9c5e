"""Run directories that survive: one owner at a time, atomic writes, checked space.

- ``accept`` is the one gate of a run directory: it checks writability, refuses a directory that
  already holds a run (or, on resume, one written with another config) *before anything in it
  is written*, takes the directory's lock, then writes ``config.json`` / ``run.json``.
- ``RunLock``: ``run.lock`` holds the owner's pid and host under an ``flock``; the kernel drops
  the flock when the owner dies, so a stale lock (dead pid) is taken over and a live owner is
  refused with its pid and host. An owner that exits normally empties the file (``atexit``), so
  the "took over the stale lock" note means that the previous owner was killed.
- ``atomic_write`` (and ``write_text``, ``write_json``, ``savez``, ``savefig``; in ``atomic.py``,
  exported here): every file a run writes goes to a temporary name in the same directory, is
  fsync'ed and ``os.replace``'d onto the final name, so a crash or a full disk leaves the
  previous version, never a truncated one.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import fcntl
import json
import os
import shutil
import socket
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

# the atomic writes, exported here: a run's files are written as rundir.write_json(...) etc.
from hdmpjax.training.atomic import atomic_write, savefig, savez, write_json, write_text  # noqa: F401

LOCK = "run.lock"
RUN_FILES = ("run.json", "config.json", "metrics.csv", "summary.json", "checkpoints")
"""What makes a directory hold a run: a new run refuses such an ``--out``."""


class RunDirError(ValueError):
    """A run directory that cannot be used (in use, holding another run, unwritable, full)."""


def _cause(err: OSError) -> str:
    return err.strerror or os.strerror(err.errno or 0) or type(err).__name__


def check_writable(out: str | Path) -> None:
    """Creates ``out`` if needed and writes (then removes) a probe file in it; ``RunDirError``
    names the path and the cause (not a directory, read-only, permission, no space)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RunDirError(f"cannot use --out {out}: it is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe.", dir=out)
        try:
            os.write(fd, b"x" * 4096)
            os.fsync(fd)
        finally:
            os.close(fd)
            os.unlink(probe)
    except OSError as err:
        raise RunDirError(f"cannot write to {err.filename or out}: {_cause(err)}") from None


def check_space(out: str | Path, bytes_per_checkpoint: int, checkpoints: int = 2) -> None:
    """``RunDirError`` ("No space left on device") when the file system of ``out`` has less free
    space than ``checkpoints`` checkpoints of ``bytes_per_checkpoint`` (the pre-trained state and
    the next step; older steps are deleted only after a new one is complete)."""
    free = shutil.disk_usage(out).free
    need = checkpoints * bytes_per_checkpoint
    if free < need:
        raise RunDirError(
            f"cannot write to {out}: {os.strerror(errno.ENOSPC)}: {free} bytes free, the run "
            f"needs {bytes_per_checkpoint} bytes per checkpoint ({need} for the pre-trained "
            f"state and the next)"
        )


class RunLock:
    """``out/run.lock``: an exclusive ``flock`` held until the process ends or its command is
    done with the run (``release_held``), and the owner's ``{"pid", "host"}`` in the file for
    the message of a refused second process. The lock file is never deleted (deleting a lock
    file others may have opened breaks ``flock``)."""

    _held: dict[Path, RunLock] = {}

    def __init__(self, out: str | Path):
        self.path = Path(out).absolute() / LOCK
        self.fd: int | None = None

    @staticmethod
    def me() -> dict:
        return {"pid": os.getpid(), "host": socket.gethostname()}

    def owner(self) -> dict | None:
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return None

    def acquire(self) -> RunLock:
        held = RunLock._held.get(self.path)
        if held is not None:  # this process holds it already (re-entrant)
            return held
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            owner = self.owner() or {}
            raise RunDirError(
                f"{self.path.parent} is in use by process {owner.get('pid', '?')} on host "
                f"{owner.get('host', '?')} (it holds {self.path}); wait for it to end or choose "
                "another --out"
            ) from None
        previous = self.owner()
        if previous and previous != self.me():
            print(
                f"note: took over the stale lock {self.path} of process {previous.get('pid')} "
                f"on host {previous.get('host')} (no longer running)",
                file=sys.stderr,
                flush=True,
            )
        data = json.dumps(self.me()).encode()
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)
        os.fsync(fd)
        self.fd = fd
        RunLock._held[self.path] = self
        atexit.register(self.release)
        return self

    def release(self) -> None:
        """Empties the file (no owner) and drops the flock."""
        if self.fd is None:
            return
        RunLock._held.pop(self.path, None)
        atexit.unregister(self.release)
        with contextlib.suppress(OSError):  # a removed directory: the flock still goes
            os.ftruncate(self.fd, 0)
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)
        self.fd = None

    @classmethod
    def holds(cls, out: str | Path) -> bool:
        return (Path(out).absolute() / LOCK) in cls._held

    @classmethod
    def release_held(cls, out: str | Path) -> None:
        """Drops this process's lock of ``out``, if it holds it: a command done with its run
        (``hdmpjax train`` called in-process, then ``hdmpjax eval`` in another process)."""
        held = cls._held.get(Path(out).absolute() / LOCK)
        if held is not None:
            held.release()


def existing_run(out: Path) -> list[str]:
    """The files of ``RUN_FILES`` that ``out`` holds."""
    return [name for name in RUN_FILES if (out / name).exists()]


def config_differences(saved: dict, new: dict, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two nested config dicts, as ``key: a -> b``."""
    out = []
    for key in sorted(set(saved) | set(new)):
        a, b = saved.get(key, "<absent>"), new.get(key, "<absent>")
        if isinstance(a, dict) and isinstance(b, dict):
            out += config_differences(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key}: {a!r} -> {b!r}")
    return out


def _with_added(saved: dict, config: dict, added: Sequence[str]) -> dict:
    """``saved`` with each dotted key in ``added`` (keys it lacks) at its value in ``config``."""
    saved = json.loads(json.dumps(saved))
    for key in added:
        *groups, name = key.split(".")
        node, value = saved, config
        for group in groups:
            node, value = node.setdefault(group, {}), value[group]
        if name not in node:
            node[name] = value[name]
    return saved


def _check(out: Path, config: dict, resume: bool, added: Sequence[str] = ()) -> None:
    if resume:
        saved = out / "config.json"
        if not saved.exists():
            raise RunDirError(f"cannot resume {out}: it has no config.json")
        diff = config_differences(_with_added(json.loads(saved.read_text()), config, added), config)
        if diff:
            raise RunDirError(
                f"cannot resume {out}: its config.json differs from this config ({'; '.join(diff)})"
            )
        return
    found = existing_run(out)
    if found:
        raise RunDirError(
            f"{out} already holds a run ({', '.join(found)}): resume it or choose another --out"
        )


def accept(
    out: str | Path,
    config: dict,
    resume: bool,
    record: dict | None = None,
    added: Sequence[str] = (),
) -> None:
    """The gate of a run directory: not another run's (or, on resume, this config's run),
    checked before anything in ``out`` is written; then the lock (held until the process ends or
    ``hdmpjax train`` is done with the run, refused while another process holds it), the check
    again under it, a writability probe, and ``config.json`` (and ``run.json``: ``record``)
    written. On resume ``added`` names the keys the saved config lacks (added to hdmpjax since
    it was written); config.json gains them. Called again in the same process for the same
    ``out`` it only checks the config."""
    out = Path(out)
    config = json.loads(json.dumps(config))  # tuples -> lists, as config.json reads back
    if RunLock.holds(out):
        saved = out / "config.json"
        if saved.exists():
            diff = config_differences(json.loads(saved.read_text()), config)
            if diff:
                raise RunDirError(f"{out}: config.json differs from this config ({diff})")
            return
    if out.exists() and not out.is_dir():
        raise RunDirError(f"cannot use --out {out}: it is not a directory")
    _check(out, config, resume, added)  # read-only: a refused run writes nothing
    try:
        out.mkdir(parents=True, exist_ok=True)
        RunLock(out).acquire()  # opening an existing lock file writes nothing
    except OSError as err:
        raise RunDirError(f"cannot write to {err.filename or out}: {_cause(err)}") from None
    _check(out, config, resume, added)  # again: another process may have started one meanwhile
    check_writable(out)  # a probe file, written and removed by the owner only
    if resume and added:
        write_json(out / "config.json", config)
    if not resume:
        if record is not None:
            write_json(out / "run.json", record, indent=None)
        write_json(out / "config.json", config)


def describe(err: BaseException, out: str | Path) -> str:
    """One line for an error that an ``OSError`` caused: the path and the cause."""
    seen, e = set(), err
    while e is not None and not isinstance(e, OSError) and id(e) not in seen:
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    if not isinstance(e, OSError):
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        return f"{out}: {type(err).__name__}: {first}"
    return f"cannot write to {e.filename or out}: {_cause(e)}"
