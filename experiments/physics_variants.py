"""The throughput levers of ``bench_physics.py``: a ``--variant`` string
(``max_contact_points=16,timestep=0.004,precision=default,disable=contact``) parsed into
``SceneConfig`` keys, a matmul precision and MuJoCo disable flags, the env it names, and the
contact slots and constraint rows a step of that env carries."""

from __future__ import annotations

import dataclasses

import mujoco
from mujoco import mjx

from hdmpjax.envs import UR3PickPlace
from hdmpjax.envs.scene_config import SceneConfig, for_batch

DISABLE = {"contact": mujoco.mjtDisableBit.mjDSBL_CONTACT,
           "constraint": mujoco.mjtDisableBit.mjDSBL_CONSTRAINT}  # fmt: skip


def parse_variant(text: str) -> tuple[dict, str, int]:
    """``"max_contact_points=16,precision=default,disable=contact"`` -> (SceneConfig keys,
    matmul precision, MuJoCo disable flags: ``contact`` drops collision and contact rows,
    ``constraint`` every constraint, for the ablation rows of the profile)."""
    fields = {f.name: f.type for f in dataclasses.fields(SceneConfig)}
    keys, precision, disable = {"impl": "jax"}, "highest", 0  # MJX-JAX unless impl= says
    for item in filter(None, text.split(",")):
        name, _, value = item.partition("=")
        if name == "precision":
            precision = value
        elif name == "disable" and value in DISABLE:
            disable |= int(DISABLE[value])
        elif name in fields and fields[name] in ("int", int):
            keys[name] = int(value)
        elif name in fields and fields[name] in ("float", float):
            keys[name] = float(value)
        elif name == "impl":
            keys[name] = value
        else:
            numbers = [k for k, t in fields.items() if t in ("int", int, "float", float)]
            raise SystemExit(
                f"variant key {name!r} is not a number SceneConfig key ({numbers}), impl,"
                f" precision or disable={'|'.join(DISABLE)}"
            )
    return keys, precision, disable


def make_variant(text: str, batch: int = 1) -> tuple[UR3PickPlace, dict, str]:
    """The env of a ``--variant`` (its disable flags applied) for up to ``batch`` episodes at
    once, its SceneConfig keys and its matmul precision."""
    keys, precision, disable = parse_variant(text)
    env = UR3PickPlace(for_batch(SceneConfig(**keys), batch))
    if disable:  # an ablation: the same model without its contacts / constraints
        env.mj_model.opt.disableflags |= disable
        env.mjx_model = mjx.put_model(env.mj_model, impl=env.config.impl)
    return env, keys, precision


def buffer_sizes(env: UR3PickPlace, d0: mjx.Data) -> dict:
    """Contact slots and constraint rows per episode that a step carries: MJX-JAX's from its
    data's shapes, MJX-Warp's fixed buffers from the env's config."""
    if env.config.impl == "warp":
        c = env.config
        return {"ncon_slots": c.warp_nconmax, "nefc": c.warp_njmax, "warp_worlds": c.warp_worlds}
    return {"ncon_slots": int(d0._impl.contact.dist.shape[-1]),
            "nefc": int(d0._impl.efc_J.shape[-2])}  # fmt: skip
