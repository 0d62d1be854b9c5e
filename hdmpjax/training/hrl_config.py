"""The config every HRL experiment shares (``HRLConfig``, with its DMP constants ``DMPConfig``)
and what follows from it alone: the episodes one iteration steps together and pre-training's
step-size settings. Experiments subclass ``HRLConfig`` with their own task and defaults."""

from __future__ import annotations

import dataclasses

from hdmpjax.dmp.transformation import DMPSystem
from hdmpjax.overrides import ConfigError, added_key
from hdmpjax.rl.ddpg import DDPGConfig
from hdmpjax.rl.hierarchy_config import HierarchyConfig
from hdmpjax.tasks.via_point import ViaPointTask
from hdmpjax.training.train import TrainConfig


@dataclasses.dataclass(frozen=True)
class DMPConfig:
    """Constants of the transformation system (eq. 1) and its fit."""

    K: float = 100.0
    """Spring constant."""
    D: float = 20.0
    """Damping (2 sqrt(K): critically damped)."""
    formulation: str = "unscaled"
    """'paper' ((g - x0) f), 'unscaled', 'pastor' or 'rotated' (f turned and stretched with the
    option's displacement, ``transformation``). The options use 'unscaled': when the
    meta-controller moves a goal, the paper's (g - x0) scale multiplies the shape by the ratio of
    amplitudes (5x for the first via-point here: a 0.69 m path with a 7 cm dip below the start,
    against 0.38 m unscaled, measured with goals set to the via-points; docs/BENCHMARKS.md)."""
    min_amplitude: float = 0.01
    """Dimensions whose |g - x0| is below this [m] take a unit forcing scale."""

    def system(self) -> DMPSystem:
        return DMPSystem(
            K=self.K, D=self.D, formulation=self.formulation, min_amplitude=self.min_amplitude
        )


@dataclasses.dataclass(frozen=True)
class HRLConfig:
    """What every HRL experiment configures (experiments subclass it with their own task and
    defaults); the defaults here are the via-point experiment's (paper sec. IV)."""

    seeds: int = 5
    """Independent training runs per agent (vmapped)."""
    seed: int = 0
    """Base PRNG seed."""
    demo_seed: int = 0
    """Seed of the synthetic demonstration."""
    pretrain_iters: int = 20_000
    """Adam steps of actor pre-training (eps 1e-3: paper sec. III-A)."""
    pretrain_lr: float = added_key(1e-4, since="2026-12-18")
    """Adam's step size in pre-training (the paper's 1e-4), constant, or where
    ``pretrain_lr_end`` is set the start of a cosine decay to it."""
    pretrain_lr_end: float | None = added_key(None, since="2026-12-18")
    """The step size pre-training decays to over ``pretrain_iters`` (cosine); None: constant."""
    pretrain_standardized: bool = added_key(False, since="2026-12-18")
    """Each actor output's regression error in units of its target's std (``fit_actor``): the
    paper's loss sums raw squared errors, where the largest-scale output dominates. The run's
    reported pre-training losses are then in these units."""
    goal_jitter: float = 0.03
    """Std [m] of the goal inputs' jitter in sub-actor pre-training (see ``option_targets``)."""
    goal_margin: float = 0.1
    """Goals are kept inside the demonstration's bounding box grown by this margin [m]."""
    goal_copies: int = 8
    """Jittered copies of each option's samples in sub-actor pre-training."""
    task: ViaPointTask = ViaPointTask()
    dmp: DMPConfig = DMPConfig()
    hierarchy: HierarchyConfig = HierarchyConfig(sub_noise=0.1)
    sub: DDPGConfig = DDPGConfig(prior_weight=1.0)
    meta: DDPGConfig = DDPGConfig(actor_lr=3e-4, batch_size=64)
    train: TrainConfig = TrainConfig(num_envs=64, meta_updates=32, actor_delay=30)

    def __post_init__(self):
        end = self.pretrain_lr_end
        if not (isinstance(self.pretrain_lr, float) and self.pretrain_lr > 0):
            raise ConfigError(f"pretrain_lr must be a step size > 0, got {self.pretrain_lr!r}")
        if end is not None and not (isinstance(end, (int, float)) and 0 < end <= self.pretrain_lr):
            bound = f"(0, pretrain_lr={self.pretrain_lr}]"
            raise ConfigError(f"pretrain_lr_end must be None or in {bound}, got {end!r}")


def check_buffer(cfg: HRLConfig) -> None:
    """``ValueError`` naming the keys when the sub-controller's replay buffer cannot hold one
    iteration's transitions (``train.num_envs`` x ``task.num_steps`` per seed): checked before
    a run directory is touched, instead of the replay write refusing it inside the compile."""
    per_iteration = cfg.train.num_envs * cfg.task.num_steps
    if per_iteration > cfg.train.sub_buffer:
        raise ValueError(
            f"train.sub_buffer={cfg.train.sub_buffer} cannot take one iteration's "
            f"{per_iteration} transitions (train.num_envs x task.num_steps); raise it"
        )


def episodes_at_once(cfg: HRLConfig, lanes: int | None = None) -> int:
    """Episodes one training iteration steps together: every lane's (``cfg.seeds`` unless
    given) ``train.num_envs`` exploring episodes and its greedy one (``train.py``'s
    ``rollouts``); what MJX-Warp's shared contact buffer must hold (``envs.for_batch``)."""
    return (cfg.seeds if lanes is None else lanes) * (cfg.train.num_envs + 1)


def pretrain_settings(cfg: HRLConfig) -> dict:
    """``fit_actor``'s keyword arguments for pre-training under ``cfg`` (after ``num_iters``)."""
    return {
        "learning_rate": cfg.pretrain_lr,
        "final_learning_rate": cfg.pretrain_lr_end,
        "standardized": cfg.pretrain_standardized,
    }
