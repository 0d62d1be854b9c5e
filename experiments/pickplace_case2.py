"""Experiment ``pickplace_case2``: paper sec. V-C case 2 (the object moved; Figs. 8-11).

Same as ``pickplace`` with the object 8 cm further left and its own demonstration.
"""

from pickplace import CPU_PRESET  # noqa: F401  (the same tiny CPU run)

from hdmpjax.training.pickplace import PickPlaceConfig


def config() -> PickPlaceConfig:
    return PickPlaceConfig(case=2)
