"""Where an ``mjx.step`` of the pick-place scene spends its time: the cumulative stages of
``mujoco/mjx/_src/forward.py`` (3.17) timed as separate programs, and their differences
(``experiments/bench_physics.py --profile`` writes them with the throughput rows)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from benchmark import timed  # experiments/benchmark.py: compile apart, best of repeats
from mujoco import mjx

from hdmpjax.envs import UR3PickPlace


def batched(d: mjx.Data, batch: int) -> mjx.Data:
    """``batch`` copies of ``d`` stacked on a new leading axis (broadcast, not reset per env)."""
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *jnp.shape(x))), d)


def _stage(m: mjx.Model, d: mjx.Data, upto: str) -> mjx.Data:
    """``mjx.step``'s work up to and including ``upto`` (mujoco 3.17 ``forward.py`` order)."""
    if upto == "step":
        return mjx.step(m, d)
    if upto == "forward":
        return mjx.forward(m, d)
    d = mjx.kinematics(m, d)
    d = mjx.com_pos(m, d)
    d = mjx.crb(m, d)
    d = mjx.factor_m(m, d)
    if upto == "smooth":
        return d
    d = mjx.collision(m, d)
    if upto == "collision":
        return d
    return mjx.transmission(m, mjx.make_constraint(m, d))  # "position" = mjx.fwd_position


PROFILE_STAGES = ("smooth", "collision", "position", "forward", "step")


def profile_stages(env: UR3PickPlace, d0: mjx.Data, batch: int, nstep: int, repeats: int) -> dict:
    """Seconds per batched call of each cumulative stage of a step and their differences:
    ``smooth`` (kinematics, com, crb, factor M), ``collision`` (broad + narrow phase),
    ``constraint`` (make_constraint + transmission), ``solve`` (velocity, actuation, acceleration
    and the constraint solver) and ``integrate``. Each stage is scanned ``nstep`` times on its own
    output (the state of ``d0`` after one step, its contacts active), so launch overhead is
    amortised as in a rollout."""
    m = env.mjx_model
    d1 = jax.jit(mjx.step)(m, d0)
    data = batched(d1, batch)
    per_call = {}
    for upto in PROFILE_STAGES:

        def run(d, upto=upto):
            def body(d, _):
                with jax.numpy_rank_promotion("allow"):
                    return jax.vmap(lambda x: _stage(m, x, upto))(d), None

            return jax.lax.scan(body, d, length=nstep)[0]  # all of it: nothing is dead code

        compile_s, run_s = timed(run, data, repeats=repeats)
        per_call[upto] = {"compile_s": compile_s, "s_per_call": run_s / nstep}
    t = {k: v["s_per_call"] for k, v in per_call.items()}
    parts = {"smooth": t["smooth"], "collision": t["collision"] - t["smooth"],
             "constraint": t["position"] - t["collision"], "solve": t["forward"] - t["position"],
             "integrate": t["step"] - t["forward"]}  # fmt: skip
    return {"batch": batch, "nstep": nstep, "stages": per_call, "parts_s": parts,
            "parts_share": {k: v / t["step"] for k, v in parts.items()}}  # fmt: skip
