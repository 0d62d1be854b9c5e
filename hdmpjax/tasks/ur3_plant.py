"""The UR3 in MJX as the plant that tracks a DMP's TCP position reference.

The DMP produces the TCP position at 125 Hz; orientation and gripper are held at the
demonstration's values (the V-A / V-B reaches keep the tool's attitude). Each step runs the
environment's IK and physics sub-steps; the measured position is the TCP site in MJX.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
from jax import Array

from hdmpjax.envs.ur3_pickplace import EnvState, UR3PickPlace, make_action


class UR3Plant(NamedTuple):
    env: UR3PickPlace
    quat: Array  # (4,) wxyz tool orientation held during the reach
    gripper: Array  # () 0 open, 1 closed

    def reset(self, key: Array) -> EnvState:
        return self.env.reset(key)

    def step(self, state: EnvState, reference: Array) -> tuple[EnvState, Array]:
        action = make_action(reference, self.quat, self.gripper)
        state = self.env.step(state, action)
        return state, state.data.site_xpos[self.env.tcp_site]


def make_plant(quat, gripper: float = 0.0, env: UR3PickPlace | None = None) -> UR3Plant:
    """A plant around a (default) pick-and-place environment."""
    env = UR3PickPlace() if env is None else env
    return UR3Plant(env=env, quat=jnp.asarray(quat, jnp.float32), gripper=jnp.asarray(gripper))
