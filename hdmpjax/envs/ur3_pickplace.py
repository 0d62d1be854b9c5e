"""UR3 pick-and-place on MuJoCo MJX (paper §V-C), pure JAX in mujoco_playground style.

One environment; ``jax.vmap`` over episodes. The action is the end-effector reference at 125 Hz,

    action = [p* (3, m, world), q* (4, wxyz), e (1, 0 open .. 1 closed)]   shape (8,)

Each control step solves damped-least-squares IK warm-started from the previous joint reference
(hdmpjax.robot.kinematics.ik), then ``lax.scan``s the physics sub-steps with the joint reference
interpolated linearly from q_ref to q_new and a velocity feed-forward through the position servo
(gains from a tracking probe, docs/PHYSICS.md):

.. math::  u_s = q_{ref} + \\tfrac{s+1}{n}(q_{new} - q_{ref}) + \\tfrac{k_v}{k_p}\\,\\dot q_{ff},
           \\qquad \\dot q_{ff} = (q_{new} - q_{ref}) / \\Delta t_{ctrl}

so that the actuator force kp(u - q) - kv q̇ = kp(q_s - q) + kv(q̇_ff - q̇). The gripper target is
e · 0.0425 m.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

from hdmpjax.envs._mjx import mjx
from hdmpjax.envs.scene_config import SceneConfig, default_config, resolve_impl
from hdmpjax.envs.scene_model import quiet_iteration_limit, scene_model
from hdmpjax.robot import kinematics
from hdmpjax.typing import Array, Float

ARM_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
GRIPPER_STROKE = 0.0425
"""Finger travel [m] at e = 1 (ctrlrange of the ``gripper`` actuator)."""


def _mjx_rank_rules():
    """MJX internals rely on implicit rank promotion; allow it there even under a strict config."""
    return jax.numpy_rank_promotion("allow")


@struct.dataclass
class EnvState:
    """Carried environment state."""

    data: mjx.Data
    q_ref: Float[Array, 6]
    """Joint reference of the last control step (IK warm start)."""
    metrics: dict[str, Array]
    step: Array


def make_action(pos: Array, quat: Array, gripper: Array) -> Float[Array, 8]:
    """Packs (3,), (4,), () into the (8,) action."""
    return jnp.concatenate([jnp.asarray(pos), jnp.asarray(quat), jnp.reshape(gripper, (1,))])


def object_start(config: SceneConfig, key: Array) -> Float[Array, 3]:
    """The object centre that ``UR3PickPlace.reset(key)`` places: object_pos + uniform xy noise
    (no model needed: the evaluation reads episode starts from it)."""
    noise = jax.random.uniform(key, (2,), minval=-1.0, maxval=1.0) * config.object_noise
    return jnp.asarray(config.object_pos).at[:2].add(noise)


class UR3PickPlace:
    """UR3 + parallel gripper + cylinder + shelf (mjcf/pickplace.xml) driven by end-effector
    references."""

    def __init__(self, config: SceneConfig | None = None):
        self.config = resolve_impl(config if config is not None else default_config())
        c = self.config
        m = scene_model(c)
        self.mj_model = m
        self.mjx_model = mjx.put_model(m, impl=c.impl)
        if c.impl == "warp":
            self.mjx_model = quiet_iteration_limit(self.mjx_model)
        self.n_substeps = int(round(c.ctrl_dt / m.opt.timestep))
        name2id = mujoco.mj_name2id
        self.tcp_site = name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp")
        self.object_body = name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        obj_joint = name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object")
        self.object_qadr = int(m.jnt_qposadr[obj_joint])
        self.arm_qadr = np.array(
            [m.jnt_qposadr[name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in ARM_JOINTS]
        )
        self.arm_act = np.array([name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in ARM_JOINTS])
        self.gripper_act = name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "gripper")
        self.kp = jnp.asarray(m.actuator_gainprm[self.arm_act, 0])
        self.kv = jnp.asarray(-m.actuator_biasprm[self.arm_act, 2])
        home = name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
        self.home_qpos = jnp.asarray(m.key_qpos[home])
        self.home_ctrl = jnp.asarray(m.key_ctrl[home])
        self.home_q = self.home_qpos[self.arm_qadr]
        self.finger_qadr = int(m.jnt_qposadr[name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "finger_left")])

    def _make_data(self) -> mjx.Data:
        """Zeroed MJX data of the backend (MJX-Warp sizes its buffers from the MjModel; its
        contact buffer is shared by the batch: ``SceneConfig.warp_worlds``)."""
        c = self.config
        if c.impl == "warp":
            naconmax = c.warp_nconmax * c.warp_worlds
            return mjx.make_data(self.mj_model, impl="warp", naconmax=naconmax, njmax=c.warp_njmax)
        return mjx.make_data(self.mjx_model)

    # ------------------------------------------------------------------ control
    def joint_targets(self, q_ref: Array, action: Array) -> kinematics.IKResult:
        """IK of the action's pose, warm-started from q_ref."""
        cfg = self.config
        return kinematics.ik(action[:3], action[3:7], q_ref, cfg.ik_iterations, cfg.ik_damping)

    def substep_ctrl(
        self, q_ref: Array, q_new: Array, frac: Array, gripper: Array
    ) -> Float[Array, 7]:
        """Actuator controls at sub-step fraction ``frac`` = (s+1)/n (module docstring)."""
        q_s = q_ref + frac * (q_new - q_ref)
        if self.config.velocity_feedforward:
            q_s = q_s + self.kv / self.kp * (q_new - q_ref) / self.config.ctrl_dt
        ctrl = jnp.zeros(self.mj_model.nu).at[self.arm_act].set(q_s)
        return ctrl.at[self.gripper_act].set(jnp.clip(gripper, 0.0, 1.0) * GRIPPER_STROKE)

    # ------------------------------------------------------------------ API
    def reset(self, key: Array) -> EnvState:
        """Home configuration, object at ``object_start(config, key)``, zero velocities."""
        obj = object_start(self.config, key)
        qpos = self.home_qpos.at[self.object_qadr : self.object_qadr + 3].set(obj)
        with _mjx_rank_rules():
            data = self._make_data().replace(qpos=qpos, ctrl=self.home_ctrl)
            data = mjx.forward(self.mjx_model, data)
        pos, quat = kinematics.fk(self.home_q)
        action = make_action(pos, quat, 0.0)
        ik0 = kinematics.IKResult(self.home_q, jnp.zeros(()), jnp.zeros(()), jnp.zeros((), bool))
        metrics = self._metrics(data, action, ik0)
        return EnvState(
            data=data, q_ref=self.home_q, metrics=metrics, step=jnp.zeros((), jnp.int32)
        )

    def step(self, state: EnvState, action: Float[Array, 8]) -> EnvState:
        """One 125 Hz control step: IK → n physics sub-steps (lax.scan) → metrics."""
        res = self.joint_targets(state.q_ref, action)
        fracs = jnp.arange(1, self.n_substeps + 1) / self.n_substeps

        def substep(data: mjx.Data, frac: Array) -> tuple[mjx.Data, None]:
            data = data.replace(ctrl=self.substep_ctrl(state.q_ref, res.q, frac, action[7]))
            with _mjx_rank_rules():
                return mjx.step(self.mjx_model, data), None

        data, _ = jax.lax.scan(substep, state.data, fracs)
        metrics = self._metrics(data, action, res)
        return EnvState(data=data, q_ref=res.q, metrics=metrics, step=state.step + 1)

    def _metrics(self, data: mjx.Data, action: Array, res: kinematics.IKResult) -> dict[str, Array]:
        """Tracking, IK, object and health terms (all float32/float64 scalars except object_pos
        (3,))."""
        cfg = self.config
        obj_pos = data.xpos[self.object_body]
        _, x, y, _ = data.xquat[self.object_body]
        upright = 1.0 - 2.0 * (x * x + y * y)  # z-component of the object's axis
        placed = (jnp.linalg.norm(obj_pos - jnp.asarray(cfg.place_target)) < cfg.place_tol) & (
            upright > cfg.upright_cos
        )
        finite = jnp.all(jnp.isfinite(data.qpos)) & jnp.all(jnp.isfinite(data.qvel))
        # Held: gripper commanded closed, fingers stopped short of full closure by something between
        # them (object radius 0.02 -> finger travel ≈ 0.023 of 0.0425), object centre near the TCP.
        finger = data.qpos[self.finger_qadr]
        near = jnp.linalg.norm(obj_pos - data.site_xpos[self.tcp_site]) < 0.04
        grasped = (action[7] > 0.5) & (finger < 0.9 * GRIPPER_STROKE) & near
        return {
            "tcp_err": jnp.linalg.norm(data.site_xpos[self.tcp_site] - action[:3]),
            "ik_pos_err": res.pos_err,
            "ik_rot_err": res.rot_err,
            "ik_clamped": res.clamped.astype(jnp.float32),
            "object_pos": obj_pos,
            "object_upright": upright,
            "on_shelf": placed.astype(jnp.float32),
            "grasped": grasped.astype(jnp.float32),
            "finger_closure": finger / GRIPPER_STROKE,
            "nonfinite": (~finite).astype(jnp.float32),
        }
