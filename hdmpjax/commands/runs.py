"""What a run directory records of how it was made, and how every command rebuilds it.

``run.json`` holds the experiment's name, the ``--set`` overrides and, for ``--demo`` runs, the
demonstration: a byte copy in the run directory (``demo.csv`` / ``demo.npz``), its SHA-256 and
the path it came from; ``config.json`` the whole config it ran with. ``eval`` and ``--resume``
rebuild the config from ``config.json`` (not from today's defaults plus the overrides) and the
task sized to the demo through ``load_run``, so both use the run's own config and demo even after
a default has changed or the original file is gone or edited.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

from hdmpjax import registry


class RunError(ValueError):
    """A run directory that cannot be rebuilt (no run.json, a missing or altered demo copy)."""


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def user_demo(experiment: registry.Experiment, cfg, path: Path, gripper_column: str | None):
    """``(cfg, demo)``: the demo file at ``path`` read, checked and adapted to the experiment's
    task (``experiment.demo``); raises ``DemoError`` naming the problem (nothing is written)."""
    from hdmpjax.demo.user import load_any

    if not experiment.demo:
        from hdmpjax.demo import DemoError

        raise DemoError(f"{experiment.name} takes no demonstration (its task defines none)")
    demo = load_any(path, gripper_column)
    return registry.resolve(experiment.demo)(cfg, demo, str(path))


def demo_record(path: Path, gripper_column: str | None) -> dict:
    """The ``run.json`` entry of a ``--demo`` file (its copy is written by ``copy_demo``)."""
    return {
        "file": "demo" + (Path(path).suffix or ".csv"),
        "sha256": sha256(path),
        "source": str(Path(path).resolve()),
        "gripper_column": gripper_column,
    }


def copy_demo(path: Path, out: Path, record: dict) -> None:
    """The demo's bytes into the run directory (atomically), checked against its hash."""
    from hdmpjax.training import rundir

    data = Path(path).read_bytes()
    if hashlib.sha256(data).hexdigest() != record["sha256"]:
        raise RunError(f"{path} changed while the run started; start it again")
    rundir.atomic_write(out / record["file"], lambda fh: fh.write(data), binary=True)


def read_record(run: Path) -> dict:
    record = Path(run) / "run.json"
    if not record.exists():
        raise RunError(f"{run} is not a run directory: it has no run.json")
    return json.loads(record.read_text())


def extend_run(run: Path, cfg, extended, extra: list[str]) -> list[str]:
    """Records a resume's budget change in ``run`` (``config.json`` and ``run.json``'s
    overrides, atomically; the caller holds the run's lock); returns the changes."""
    from hdmpjax.overrides import to_dict
    from hdmpjax.training import rundir

    before, after = (json.loads(json.dumps(to_dict(c))) for c in (cfg, extended))
    record = read_record(run)
    record["overrides"] = [*record["overrides"], *extra]
    rundir.write_json(Path(run) / "config.json", after)
    rundir.write_json(Path(run) / "run.json", record, indent=None)
    return rundir.config_differences(before, after)


def load_run(run: Path):
    """``(experiment, cfg, demo, added)`` of the run directory ``run``: the registry entry, the
    config as the run's ``config.json`` records it (``overrides.restore``: today's defaults do
    not leak into a run made before they changed; ``added``: the keys added to hdmpjax since,
    at the value before each existed), the task sized to the run's demo, and the demo in the
    runner's form (None: the experiment's generated demo)."""
    from hdmpjax.overrides import ConfigError, restore

    saved = read_record(run)
    experiment = registry.get(saved["experiment"])
    stored = Path(run) / "config.json"
    if not stored.exists():
        raise RunError(f"{run} has no config.json: it cannot be rebuilt as it ran")
    try:
        cfg, added = restore(experiment.make_config(), json.loads(stored.read_text()))
    except ConfigError as err:
        raise RunError(f"{stored} cannot be read by this hdmpjax: {err}") from None
    entry = saved.get("demo")
    if not entry:
        return experiment, cfg, None, added
    copy = Path(run) / entry["file"]
    if not copy.exists():
        raise RunError(f"{run} was trained on a demo, but its copy {copy.name} is missing")
    if sha256(copy) != entry["sha256"]:
        raise RunError(f"{copy} is not the demo the run was trained on (its SHA-256 differs)")
    cfg, demo = user_demo(experiment, cfg, copy, entry.get("gripper_column"))
    return experiment, cfg, demo, added


def describe_added(cfg, added: list[str]) -> str:
    """One line naming the keys ``load_run`` filled in and their values."""
    values = ", ".join(f"{key}={functools.reduce(getattr, key.split('.'), cfg)!r}" for key in added)
    return f"keys added to hdmpjax since the run was made, at their value before: {values}"
