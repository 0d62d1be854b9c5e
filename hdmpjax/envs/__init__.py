"""Environments on MuJoCo MJX."""

from hdmpjax.envs.ur3_pickplace import (
    EnvState,
    SceneConfig,
    UR3PickPlace,
    default_config,
    for_batch,
    make_action,
)

__all__ = ["EnvState", "SceneConfig", "UR3PickPlace", "default_config", "for_batch", "make_action"]
