"""A new run directory that starts from another run's pre-trained state, for learner studies.

``python experiments/studies/fork_pretrained.py RUN NEW key=value [key=value ...]`` then
``hdmpjax train --resume NEW``: NEW gets RUN's experiment, overrides and demo plus the given
ones, and a copy of each agent's ``checkpoints/<agent>_pretrained``; the resume restores it and
trains with the new config. Valid only for keys that neither pre-training nor the critics'
initialisation read (learning rates, update counts and batch sizes, prior weights, the actor
delay; not buffer sizes or episodes per iteration): the state is then the one NEW's own
pre-training would give, at none of its cost (11 of the 14 minutes of a CPU pick-and-place
study run). A key that changes the state's shapes (a buffer size) is refused by the restore
(``checkpoint.ShapeMismatch``, naming the array); one that changes only its values (the
exploration of the critics' probe batch) is not detected: do not fork on those.

``--new-critics`` (pick-and-place runs): keep only the pre-trained actors and build the critics
and buffers for NEW's config (``init(keys, actors)``), for keys that change the critics'
networks (``meta.critic_head``, ``meta.ensemble``); the probe episodes are then NEW's own.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from hdmpjax.commands import runs
from hdmpjax.overrides import ConfigError, apply_overrides, to_dict


def new_critics(run: Path, new: Path, source, cfg) -> None:
    """NEW's pre-trained state: RUN's actors (pre-trained under ``source``, RUN's config),
    critics and buffers initialised for ``cfg``."""
    import jax

    from hdmpjax.training import checkpoint
    from hdmpjax.training.pickplace import demonstration, make_pickplace

    if not hasattr(cfg, "case"):
        sys.exit("error: --new-critics is for pick-and-place runs")
    keys = jax.random.split(jax.random.PRNGKey(cfg.seed), cfg.seeds)
    old_init = make_pickplace(source, demonstration(source)).init
    states, losses, _ = checkpoint.restore(
        run / "checkpoints" / "hrl_pretrained", jax.eval_shape(old_init, keys)
    )
    actors = (states.agent.sub.actor, states.agent.meta.actor)
    init = make_pickplace(cfg, demonstration(cfg)).init
    fresh, report, positions = jax.block_until_ready(init(keys, actors))
    report = {**report, "sub_loss": losses["sub_loss"], "meta_loss": losses["meta_loss"]}
    target = new / "checkpoints" / "hrl_pretrained"
    shutil.rmtree(target)
    checkpoint.save(target, 0, (fresh, report, positions), keep=1)


def fork(run: Path, new: Path, extra: list[str], critics: bool = False) -> None:
    """NEW: RUN's config as its config.json records it (``runs.load_run``: today's defaults do
    not leak in) with ``extra`` applied, and RUN's pre-trained state."""
    try:
        _, source, _, _ = runs.load_run(run)
        cfg = apply_overrides(source, extra)  # unknown keys named
    except (runs.RunError, ConfigError) as err:
        sys.exit(f"error: {err}")
    record = json.loads((run / "run.json").read_text())
    record["overrides"] = [*record["overrides"], *extra]
    if new.exists():
        sys.exit(f"error: {new} exists")
    pretrained = sorted((run / "checkpoints").glob("*_pretrained"))
    if not pretrained:
        sys.exit(f"error: {run} has no pre-trained state (checkpoints/<agent>_pretrained)")
    (new / "checkpoints").mkdir(parents=True)
    for folder in pretrained:
        shutil.copytree(folder, new / "checkpoints" / folder.name)
    if record.get("demo"):  # a --demo run's copy of its demo (checked by hash on resume)
        shutil.copy2(run / record["demo"]["file"], new / record["demo"]["file"])
    (new / "run.json").write_text(json.dumps(record))
    (new / "config.json").write_text(json.dumps(to_dict(cfg), indent=2))
    if critics:
        new_critics(run, new, source, cfg)
    print(f"{new}: {', '.join(p.name for p in pretrained)}; now hdmpjax train --resume {new}")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__.split("\n\n")[1])
    flag = "--new-critics" in sys.argv
    args = [a for a in sys.argv[1:] if a != "--new-critics"]
    fork(Path(args[0]), Path(args[1]), args[2:], flag)
