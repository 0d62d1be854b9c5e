"""Experiment ``viapoint``: paper sec. IV, Fig. 3 (hierarchical vs flat DDPG, two via-points).

``make train EXP=viapoint`` (CPU is enough). Override any key: ``--set train.iterations=50``.
"""

from hdmpjax.training.viapoint import ViaPointConfig


def config() -> ViaPointConfig:
    return ViaPointConfig()
