"""The via-point experiment (paper sec. IV, Fig. 3): hierarchical vs flat DDPG from one demo that
misses two via-points (eq. 6). Its host loop is ``training.runner.run_viapoint``."""

from __future__ import annotations

import dataclasses

from hdmpjax.training.hrl_config import HRLConfig


@dataclasses.dataclass(frozen=True)
class ViaPointConfig(HRLConfig):
    """The via-point experiment: ``HRLConfig``'s defaults (its task is ``ViaPointTask``)."""
