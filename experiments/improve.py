"""Experiment ``improve``: paper sec. V-A, Fig. 5 (a poor detouring demo improved by RL on the UR3).

GPU budget by default; on CPU: ``make train EXP=improve SET="--set train.num_envs=2 ..."``.
"""

from hdmpjax.training.reach import ReachConfig


def config() -> ReachConfig:
    return ReachConfig()
