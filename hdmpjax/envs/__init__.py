"""Environments on MuJoCo MJX."""

from hdmpjax.envs.scene_config import SceneConfig, default_config, for_batch
from hdmpjax.envs.ur3_pickplace import EnvState, UR3PickPlace, make_action

__all__ = ["EnvState", "SceneConfig", "UR3PickPlace", "default_config", "for_batch", "make_action"]
