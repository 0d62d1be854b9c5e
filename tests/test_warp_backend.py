"""The MJX-Warp backend (``env.impl="warp"``) against MJX-JAX on the same controls.

MuJoCo Warp runs on the CPU too (its kernels compiled by Warp's clang), so this checks the
backend the GPU runs measure: the same case-1 reach and grasp approach tracked to the same
sub-millimetre error, the two backends' joint states within a tolerance of float32 physics.
Skipped without ``warp-lang`` (``pip install -e ".[warp]"``) and marked slow (``make test-all``):
~4 min on 2 cores with a cold Warp kernel cache, most of it the two backends' compiles."""

import jax
import numpy as np
import pytest

from hdmpjax.demo import ur3_demos
from hdmpjax.envs import SceneConfig, UR3PickPlace, for_batch

pytest.importorskip("warp", reason="MJX-Warp needs warp-lang: pip install -e '.[warp]'")

STEPS = 40
"""Control steps of the case-1 demo (0.32 s: the arm accelerating from home)."""


def _run(impl: str) -> dict:
    env = UR3PickPlace(SceneConfig(impl=impl, max_contact_points=16))
    demo = ur3_demos.pick_and_place()
    acts = np.concatenate([demo.position, demo.orientation, demo.gripper[:, None]], axis=1)
    acts = np.asarray(acts[:STEPS, None], np.float32)  # (T, 1, 8): a batch of one episode

    @jax.jit
    def rollout(keys, acts):
        state = jax.vmap(env.reset)(keys)
        state, metrics = jax.lax.scan(lambda s, a: (jax.vmap(env.step)(s, a),) * 2, state, acts)
        return state.data.qpos, metrics.metrics

    qpos, metrics = jax.device_get(rollout(jax.random.split(jax.random.PRNGKey(0), 1), acts))
    return {"qpos": qpos[0], "tcp_err": metrics["tcp_err"][:, 0], "bad": metrics["nonfinite"]}


@pytest.mark.slow
def test_warp_tracks_the_demo_as_mjx_jax_does():
    jax_run, warp_run = _run("jax"), _run("warp")
    assert warp_run["bad"].max() == 0.0
    assert warp_run["tcp_err"].max() < 1e-3, warp_run["tcp_err"].max()
    np.testing.assert_allclose(warp_run["tcp_err"], jax_run["tcp_err"], atol=2e-4)
    np.testing.assert_allclose(warp_run["qpos"], jax_run["qpos"], atol=1e-3)


@pytest.mark.slow
def test_warp_contact_buffer_holds_the_whole_batch():
    """MuJoCo Warp's contact buffer is one array for the batch: ``for_batch`` sizes it, so a
    batch of 4 resting episodes with 8 slots each keeps every episode's floor contacts (16 in
    all; with 8 slots for the whole batch, two of the cylinders sink into the floor)."""
    config = SceneConfig(impl="warp", max_contact_points=16, warp_nconmax=8)
    env = UR3PickPlace(for_batch(config, 4))
    hold = np.concatenate([[0.3, -0.2, 0.3], [0.0, 1.0, 0.0, 0.0], [0.0]]).astype(np.float32)

    @jax.jit
    def rest(keys):
        state = jax.vmap(env.reset)(keys)
        step = jax.vmap(env.step, (0, None))
        state = jax.lax.scan(lambda s, _: (step(s, hold), None), state, None, length=3)[0]
        return state.data._impl.nacon, state.metrics["object_pos"]

    nacon, object_pos = jax.device_get(rest(jax.random.split(jax.random.PRNGKey(0), 4)))
    assert int(nacon[0]) < env.config.warp_nconmax * env.config.warp_worlds
    np.testing.assert_allclose(object_pos[:, 2], object_pos[0, 2], atol=1e-5)
    assert abs(object_pos[0, 2] - env.config.object_pos[2]) < 1e-3, object_pos[0]


def test_warp_warns_of_overflows_and_not_of_the_solvers_chosen_bounds():
    """MJX-Warp prints a line per step whose solver or line search stops at its iteration
    bound (the MJCF's 5 and 8, where MJX-JAX and C MuJoCo stop silently), which fills a long
    run's log. The env keeps the overflow warnings (dropped contacts or rows change
    the physics) and drops those two."""
    from mujoco.mjx.third_party.mujoco_warp import OverflowType

    warn = OverflowType(
        int(UR3PickPlace(SceneConfig(impl="warp")).mjx_model.opt._impl.warn_overflow)
    )
    assert not warn & (OverflowType.ITERATIONS | OverflowType.LS_ITERATIONS)
    assert warn & OverflowType.NARROWPHASE and warn & OverflowType.NEFC
