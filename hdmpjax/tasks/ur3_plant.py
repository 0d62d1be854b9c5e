"""The UR3 in MJX as the plant that tracks a DMP's reference.

``UR3Plant``: the DMP produces the TCP position at 125 Hz; orientation and gripper are held at
the demonstration's values (the V-A / V-B reaches keep the tool's attitude). ``UR3PosePlant``:
the DMP produces all 7 variables (pick-and-place, V-C). Each step runs the environment's IK and
physics sub-steps; what is measured is the TCP in MJX.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
from jax import Array

from hdmpjax.envs.ur3_pickplace import EnvState, UR3PickPlace, make_action
from hdmpjax.geometry import quat_to_vector, vector_to_quat
from hdmpjax.robot import kinematics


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

    def info(self, state: EnvState) -> dict[str, Array]:
        return state.metrics


def make_plant(quat, gripper: float = 0.0, env: UR3PickPlace | None = None) -> UR3Plant:
    """A plant around a (default) pick-and-place environment."""
    env = UR3PickPlace() if env is None else env
    return UR3Plant(env=env, quat=jnp.asarray(quat, jnp.float32), gripper=jnp.asarray(gripper))


def pose_reference(position: Array, orientation: Array, gripper: Array) -> Array:
    """(T, 3), (T, 4) wxyz, (T,) -> (T, 7) option variables (x, y, z, q1, q2, q3, e)."""
    position, gripper = jnp.asarray(position), jnp.asarray(gripper)
    return jnp.concatenate(
        [position, quat_to_vector(jnp.asarray(orientation)), gripper[..., None]], axis=-1
    )


class UR3PosePlant(NamedTuple):
    """The UR3 tracking the full 7-D reference of the pick-and-place options (paper sec. V-C).

    Reference and measurement are (x, y, z, q1, q2, q3, e): the TCP position and orientation
    vector that MJX measures (orientation by forward kinematics of the measured joints, which
    matches the TCP site to 1e-15 m), and the commanded gripper e.
    """

    env: UR3PickPlace

    def reset(self, key: Array) -> EnvState:
        return self.env.reset(key)

    def step(self, state: EnvState, reference: Array) -> tuple[EnvState, Array]:
        action = make_action(reference[:3], vector_to_quat(reference[3:6]), reference[6])
        state = self.env.step(state, action)
        _, quat = kinematics.fk(state.data.qpos[self.env.arm_qadr])
        pos = state.data.site_xpos[self.env.tcp_site]
        return state, jnp.concatenate([pos, quat_to_vector(quat), reference[6:7]])

    def info(self, state: EnvState) -> dict[str, Array]:
        return state.metrics
