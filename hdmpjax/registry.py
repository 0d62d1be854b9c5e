"""The experiments, by name: one table that ``train``, ``eval``, ``plot``, ``render``, ``export``
and ``--resume`` read (in the manner of mujoco_playground's ``registry.load(name, overrides)``).

An entry names its config, its runner, its figures and how a user's demonstration becomes its
task, as ``module:attribute`` strings imported only when used (``hdmpjax --help`` imports no
JAX). Every runner has the signature ``run(cfg, out, resume=False, demo=None) -> summary``: the
one host loop (``training.runner.train_chunks``) under it gives every experiment ``--resume``
and ``train.time_limit_s``.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Sequence
from typing import Any

TINY_PICKPLACE = (
    "seeds=1",
    "pretrain_iters=20000",
    "eval_episodes=1",
    "train.num_envs=1",
    "train.iterations=1",
    "train.iterations_per_chunk=1",
    "train.sub_updates=4",
    "train.meta_updates=4",
    "train.sub_buffer=4000",
    "train.time_limit_s=0",
)
"""One episode of one seed on the UR3 in MJX: shows the pipeline end to end on a CPU (MJX on
CPU steps a few hundred physics steps per second); its numbers mean nothing."""

TINY_BLACKBOX = (
    "seeds=1",
    "eval_episodes=1",
    "train.num_envs=2",
    "train.iterations=1",
    "train.iterations_per_chunk=1",
)


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One experiment: what ``hdmpjax train NAME`` builds and runs."""

    name: str
    paper: str
    """Where it is in the paper, and what it shows (one line, for ``hdmpjax train --list``)."""
    config: str
    """``module:factory`` of the default config (the experiment as the paper runs it)."""
    runner: str
    """``module:function`` with ``run(cfg, out, resume=False, demo=None) -> dict``."""
    figures: str
    """``module:function`` drawing the run directory's figures (reads files only)."""
    demo: str = ""
    """``module:function`` turning a ``Demonstration`` into the task's array, or '' when the
    experiment has no demo of its own to replace."""
    cpu_preset: tuple[str, ...] = ()
    """``--set`` overrides for a machine without a GPU when the user gives none."""
    config_kwargs: tuple[tuple[str, Any], ...] = ()
    evaluate: str = ""
    """``module:function(run, run_cfg, cfg, demo, args) -> dict`` with which ``hdmpjax eval``
    restores the run's checkpoint and runs its policy on new episodes ('' : no ``eval``)."""
    check: str = ""
    """``module:function(cfg)`` raising ``ValueError`` that names the keys of a config the
    runner cannot run, called before the run directory is touched ('' : none)."""

    def make_config(self):
        return resolve(self.config)(**dict(self.config_kwargs))

    def check_config(self, cfg) -> None:
        """The experiment's own check, and that its episodes divide among ``train.devices``
        (ConfigError naming them), before anything is written."""
        if self.check:
            resolve(self.check)(cfg)
        train = getattr(cfg, "train", None)
        if train is not None:
            from hdmpjax.training.devices import episode_mesh

            episode_mesh(train.devices, train.num_envs)

    def run(self, cfg, out, resume: bool = False, demo=None) -> dict:
        return resolve(self.runner)(cfg, out, resume=resume, demo=demo)

    def plot(self, run) -> list:
        return resolve(self.figures)(run)


def resolve(path: str):
    """The attribute ``module:name`` (imported now)."""
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


_PLOT = "hdmpjax.commands.plot"
_PP = "hdmpjax.training.pickplace"
_BB = "hdmpjax.training.blackbox"
_EVAL = "hdmpjax.commands.evaluate"
_BUFFER = "hdmpjax.training.hrl_config:check_buffer"
EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "viapoint",
            "IV, Fig. 3: hierarchical vs flat DDPG through two via-points (CPU is enough)",
            "hdmpjax.training.viapoint:ViaPointConfig",
            "hdmpjax.training.runner:run_viapoint",
            f"{_PLOT}:plot_viapoint",
            demo="hdmpjax.demo.user:position_demo",
            check=_BUFFER,
        ),
        Experiment(
            "improve",
            "V-A, Fig. 5: a poor detouring reach on the UR3 made shorter and faster",
            "hdmpjax.training.reach:ReachConfig",
            "hdmpjax.training.reach:run_reach",
            f"{_PLOT}:plot_reach",
            demo="hdmpjax.demo.user:reach_demo",
            check=_BUFFER,
        ),
        Experiment(
            "generalize",
            "V-B, Fig. 6: one reach demo, RL to four new targets P1-P4",
            "hdmpjax.training.generalize:GeneralizeConfig",
            "hdmpjax.training.generalize:run_generalize",
            f"{_PLOT}:plot_generalize",
            demo="hdmpjax.demo.user:reach_demo",
            check=_BUFFER,
        ),
        Experiment(
            "pickplace",
            "V-C case 1, Figs. 8-11: a horizontal/vertical pick-and-place demo improved",
            f"{_PP}:PickPlaceConfig",
            f"{_PP}:run_pickplace",
            "hdmpjax.commands.plot_pickplace:plot_pickplace",
            demo="hdmpjax.demo.user:pickplace_demo",
            check=f"{_PP}:check_budget",
            cpu_preset=TINY_PICKPLACE,
            evaluate=f"{_EVAL}:evaluate_hrl",
        ),
        Experiment(
            "pickplace_case2",
            "V-C case 2, Figs. 8-11: the same with the object moved 8 cm",
            f"{_PP}:PickPlaceConfig",
            f"{_PP}:run_pickplace",
            "hdmpjax.commands.plot_pickplace:plot_pickplace",
            demo="hdmpjax.demo.user:pickplace_demo",
            check=f"{_PP}:check_budget",
            cpu_preset=TINY_PICKPLACE,
            config_kwargs=(("case", 2),),
            evaluate=f"{_EVAL}:evaluate_hrl",
        ),
        Experiment(
            "pickplace_pibb",
            "baseline of pickplace: PI^BB (reward-weighted averaging, Stulp & Sigaud 2012)",
            "hdmpjax.training.blackbox_config:pibb_config",
            f"{_BB}:run_blackbox",
            "hdmpjax.commands.plot_pickplace:plot_pickplace",
            demo="hdmpjax.demo.user:pickplace_demo",
            check=f"{_PP}:check_scene",
            cpu_preset=TINY_BLACKBOX,
            evaluate=f"{_EVAL}:evaluate_search",
        ),
        Experiment(
            "pickplace_cmaes",
            "baseline of pickplace: CMA-ES (evosax) over the same parameters",
            "hdmpjax.training.blackbox_config:cmaes_config",
            f"{_BB}:run_blackbox",
            "hdmpjax.commands.plot_pickplace:plot_pickplace",
            demo="hdmpjax.demo.user:pickplace_demo",
            check=f"{_PP}:check_scene",
            cpu_preset=TINY_BLACKBOX,
            evaluate=f"{_EVAL}:evaluate_search",
        ),
    )
}


class UnknownExperiment(KeyError):
    def __str__(self) -> str:
        return f"unknown experiment {self.args[0]!r}; available: {', '.join(EXPERIMENTS)}"


def get(name: str) -> Experiment:
    if name not in EXPERIMENTS:
        raise UnknownExperiment(name)
    return EXPERIMENTS[name]


def load(name: str, overrides: Sequence[str] = ()):
    """``(experiment, config)``: the default config of ``name`` with ``key=value`` overrides
    applied (``hdmpjax.overrides``; an unknown key is a ``ConfigError`` naming it) and every
    scene's ``impl="auto"`` resolved to the MJX backend it runs on here, so that a run's
    config.json names the backend it ran on (``envs.scene_config.resolve_scenes``)."""
    from hdmpjax.envs.scene_config import resolve_scenes
    from hdmpjax.overrides import apply_overrides

    experiment = get(name)
    cfg = apply_overrides(experiment.make_config(), list(overrides))
    return experiment, resolve_scenes(cfg)
