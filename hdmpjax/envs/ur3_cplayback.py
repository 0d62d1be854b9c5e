"""Host-side oracle: play an end-effector reference through C MuJoCo with the env's own controller.

Same MJCF, same IK and servo law as :class:`UR3PickPlace` (its ``joint_targets`` /
``substep_ctrl``, jitted), but ``mujoco.mj_step`` for the physics, so full-length demos can be
checked fast on CPU. Not jittable (a Python loop over control steps); for tests and benchmarks
only.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from hdmpjax.envs.ur3_pickplace import UR3PickPlace, make_action
from hdmpjax.geometry import path_length, vector_to_quat


def playback(
    env: UR3PickPlace,
    actions: np.ndarray,
    object_pos: np.ndarray | None = None,
    on_step: Callable[[int, mujoco.MjData], None] | None = None,
) -> dict:
    """Runs actions (T, 8) from the home keyframe; returns per-step arrays.

    ``on_step(t, data)``, if given, is called after control step t (0-based) with the live
    ``MjData`` (e.g. to render it; ``hdmpjax.render``); it must not modify the data.

    Returns:
      dict with tcp (T, 3) reached TCP, tcp_err (T,), ik_pos_err (T,), object_pos (T, 3),
      object_upright (T,), arm_force (T, 6) actuator forces at the last sub-step, shelf_contacts
      (T,) contacts of the arm or gripper with the shelf after the step, nonfinite (bool).
    """
    m = env.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    obj = np.asarray(env.config.object_pos if object_pos is None else object_pos)
    d.qpos[env.object_qadr : env.object_qadr + 3] = obj
    mujoco.mj_forward(m, d)
    targets = jax.jit(env.joint_targets)
    ctrl_fn = jax.jit(env.substep_ctrl)
    q_ref = env.home_q
    n = env.n_substeps
    shelf, robot = shelf_and_robot_geoms(m)
    keys = ("tcp", "tcp_err", "ik_pos_err", "object_pos", "object_upright", "arm_force")
    out = {k: [] for k in (*keys, "shelf_contacts")}
    for t, a in enumerate(np.asarray(actions)):
        res = targets(q_ref, jnp.asarray(a))
        for s in range(n):
            d.ctrl[:] = np.asarray(ctrl_fn(q_ref, res.q, (s + 1) / n, a[7]))
            mujoco.mj_step(m, d)
        q_ref = res.q
        tcp = d.site_xpos[env.tcp_site].copy()
        xq = d.xquat[env.object_body]
        out["tcp"].append(tcp)
        out["tcp_err"].append(np.linalg.norm(tcp - a[:3]))
        out["ik_pos_err"].append(float(res.pos_err))
        out["object_pos"].append(d.xpos[env.object_body].copy())
        out["object_upright"].append(1.0 - 2.0 * (xq[1] ** 2 + xq[2] ** 2))
        out["arm_force"].append(d.actuator_force[env.arm_act].copy())
        g1, g2 = d.contact.geom[: d.ncon].T
        out["shelf_contacts"].append(int(np.sum((shelf[g1] & robot[g2]) | (shelf[g2] & robot[g1]))))
        if on_step is not None:
            on_step(t, d)
    result = {k: np.asarray(v) for k, v in out.items()}
    result["nonfinite"] = not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all())
    return result


def shelf_and_robot_geoms(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """Masks (ngeom,) of the shelf's geoms (named ``shelf_*``) and the robot's (those of
    ``base`` and the bodies under it: links, gripper, fingers)."""
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)]
    base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
    return np.char.startswith(names, "shelf"), m.body_rootid[m.geom_bodyid] == base


def place_reference(
    env: UR3PickPlace, reference: np.ndarray, object_pos: np.ndarray | None = None
) -> dict:
    """A (T + 1, 7) pose reference (x, y, z, orientation vector, gripper e), its start included,
    played from the home keyframe with the cylinder at ``object_pos``: whether the object ends
    placed (within ``place_tol`` of ``place_target``, upright, finite), the tracked path, and
    for how many control steps the arm or gripper touched the shelf (eq. 7 does not see it; a
    path learned without physics can brush the shelf and still place)."""
    steps = jnp.asarray(reference[1:])
    actions = jax.vmap(lambda r: make_action(r[:3], vector_to_quat(r[3:6]), r[6]))(steps)
    r = playback(env, np.asarray(actions), object_pos)
    cfg = env.config
    dist = float(np.linalg.norm(r["object_pos"][-1] - np.asarray(cfg.place_target)))
    upright = float(r["object_upright"][-1])
    tcp = np.concatenate([np.asarray(reference[:1, :3]), r["tcp"]])
    return {
        "placed": bool(dist < cfg.place_tol and upright > cfg.upright_cos and not r["nonfinite"]),
        "object_to_target_m": dist,
        "object_upright": upright,
        "tracked_path_m": path_length(tcp),
        "tracking_error_max_m": float(r["tcp_err"].max()),
        "shelf_contact_steps": int(np.count_nonzero(r["shelf_contacts"])),
    }
