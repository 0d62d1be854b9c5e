"""The black-box baselines' configuration: the search space and optimiser (``BlackBoxConfig``),
``pickplace``'s task, env and budget searched by them (``PickPlaceBlackBoxConfig``), and the two
experiments' defaults (``pibb_config``, ``cmaes_config``). The search itself: ``training.blackbox``.
"""

from __future__ import annotations

import dataclasses

from hdmpjax.overrides import ConfigError
from hdmpjax.training.hrl_config import DMPConfig
from hdmpjax.training.pickplace_config import PickPlaceConfig

METHODS = ("pibb", "cmaes")


@dataclasses.dataclass(frozen=True)
class BlackBoxConfig:
    """The search space and the optimiser (``rl.rbf_options``, ``rl.blackbox``)."""

    method: str = "pibb"
    """'pibb' (reward-weighted averaging, Stulp & Sigaud 2012) or 'cmaes' (evosax)."""
    num_basis: int = 20
    """RBFs per option and dim. Max error of theta0's reference to the demo (physics off):
    10: position 2.5 mm, gripper 0.12; 20: 0.26 mm, gripper 0.007; 30: 0.06 mm."""
    goal_std: float = 0.01
    """Exploration std [m] of the goal positions (sigma = 1) where ``goal_std_per_option`` is
    empty."""
    goal_std_per_option: tuple[float, ...] = (0.002, 0.03, 0.03, 0.002, 0.002)
    """Per option (grasped, lifted, before shelf, release, destination) exploration std [m] of
    its goal; empty: ``goal_std`` for all. The grasp, release and destination goals carry eq. 7's
    point costs (10 per cm): 2 mm; the via-points 'lifted' and 'before shelf' none: 3 cm, so
    the search can cut the corners (docs/BASELINES_CPU.md; with 1 cm everywhere neither method
    improved on theta0). 5 cm (with h 50) gained more without physics, but its mean moved the
    'before shelf' goal 23 cm and failed under MJX (tracked 15 cm off, not placed); 3 cm with
    h 10 placed the object under MJX with the shorter path."""
    sigma0: float = 1.0
    """Initial step size in units of the exploration scales (PI^BB's and CMA-ES's;
    ``pickplace_cmaes`` uses 0.5: 0.25 and 1 gained less, 2 much less)."""
    weight_std: float = 0.02
    """Exploration std of the weights relative to the RMS of the option's position targets
    (0.1 made most exploring episodes miss the grasp / release by centimetres)."""
    eliteness: float = 10.0
    """PI^BB's h (without physics 20 and 50 gained more, but moved the via-points further than
    the UR3 tracks: docs/BASELINES_CPU.md)."""
    decay: float = 0.95
    """PI^BB's exploration decay per iteration (std; Sigma <- decay^2 Sigma)."""

    def __post_init__(self):
        if self.method not in METHODS:
            raise ConfigError(f"blackbox.method must be one of {METHODS}, got {self.method!r}")
        if self.num_basis < 2:
            raise ConfigError(f"blackbox.num_basis must be >= 2, got {self.num_basis}")
        for name in ("goal_std", "weight_std", "eliteness", "decay", "sigma0"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"blackbox.{name} must be > 0, got {getattr(self, name)}")
        if any(not std >= 0 for std in self.goal_std_per_option):
            raise ConfigError(
                f"blackbox.goal_std_per_option must be >= 0, got {self.goal_std_per_option}"
            )


@dataclasses.dataclass(frozen=True)
class PickPlaceBlackBoxConfig(PickPlaceConfig):
    """``pickplace``'s task, env, seeds, episode budget and evaluation, searched by
    ``blackbox``."""

    blackbox: BlackBoxConfig = BlackBoxConfig()
    dmp: DMPConfig = DMPConfig(formulation="rotated")
    """'rotated' (f turned and stretched with the option's displacement, as the HRL's shortcut
    runs use): moving the via-point goals shortens the path. Under 'unscaled' the forcing term
    keeps the demo's absolute shape, moving a goal lengthens the path and PI^BB gained 0.3
    (docs/BASELINES_CPU.md)."""
    # train: pickplace's own (128 episodes per iteration and seed, at most 40 iterations within
    # train.time_limit_s = 510 s, compile included): the same episode and wall budget as HRL


def pibb_config() -> PickPlaceBlackBoxConfig:
    """``pickplace_pibb``: PI^BB (reward-weighted averaging; Stulp & Sigaud 2012)."""
    return PickPlaceBlackBoxConfig(blackbox=BlackBoxConfig(method="pibb"))


def cmaes_config() -> PickPlaceBlackBoxConfig:
    """``pickplace_cmaes``: CMA-ES (evosax) with initial step sigma0 0.5."""
    return PickPlaceBlackBoxConfig(blackbox=BlackBoxConfig(method="cmaes", sigma0=0.5))
