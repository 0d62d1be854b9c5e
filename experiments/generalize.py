"""Experiment ``generalize``: paper sec. V-B, Fig. 6 (one demo, RL to four new targets P1-P4).

GPU budget by default; on CPU override it down (see tests/test_reach.py for a tiny run).
"""

from hdmpjax.training.generalize import GeneralizeConfig


def config() -> GeneralizeConfig:
    return GeneralizeConfig()
