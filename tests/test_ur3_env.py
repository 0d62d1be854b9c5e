"""UR3 pick-and-place: demos, the env's controller in C MuJoCo (full length), and the MJX env
itself.

MJX-JAX on CPU compiles the env step in ~60 s and runs ~600 physics steps/s, so the default run
keeps one short vmapped MJX check (compiled once per module); the full-length MJX playback is
marked slow.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hdmpjax.demo import ur3_demos as U
from hdmpjax.envs import SceneConfig, UR3PickPlace
from hdmpjax.envs.ur3_cplayback import playback


def _actions(demo, gripper=True):
    grip = demo.gripper if gripper else np.zeros_like(demo.gripper)
    return np.concatenate([demo.position, demo.orientation, grip[:, None]], axis=1)


@pytest.fixture(scope="module")
def env():
    return UR3PickPlace()


def test_demos_are_125hz_seven_variables_and_axis_aligned():
    """Case-1 demo: 125 Hz, unit quaternions, e in [0, 1], every move either vertical or
    horizontal."""
    demo = U.pick_and_place()
    np.testing.assert_allclose(np.diff(demo.time), 1 / 125)
    np.testing.assert_allclose(np.linalg.norm(demo.orientation, axis=1), 1.0, atol=1e-9)
    assert demo.gripper.min() == 0.0 and demo.gripper.max() == 1.0
    v = np.diff(demo.position, axis=0)
    moving = np.linalg.norm(v, axis=1) > 1e-7
    vertical = np.linalg.norm(v[:, :2], axis=1) < 1e-9
    horizontal = np.abs(v[:, 2]) < 1e-9
    assert np.all(vertical[moving] | horizontal[moving])
    assert vertical[moving].sum() > 100 and horizontal[moving].sum() > 100
    # starts at the robot's home TCP; both cases and the V-A / V-B demos are distinct
    np.testing.assert_allclose(demo.position[0], U.HOME_TCP)
    demos = U.all_demos()
    assert len(demos) == 4
    assert not np.allclose(
        demos["ur3_pickplace_case1"].position[400], demos["ur3_pickplace_case2"].position[400]
    )


def test_demo_seed_changes_timing_only_when_jittered():
    a, b = U.pick_and_place(seed=0), U.pick_and_place(seed=1)
    np.testing.assert_array_equal(a.position, b.position)
    c = U.pick_and_place(seed=1, time_jitter=0.1)
    assert c.num_samples != a.num_samples
    np.testing.assert_allclose(c.position[-1], a.position[-1])


@pytest.mark.parametrize("case", [1, 2])
def test_c_mujoco_playback_places_object_on_shelf(case):
    """Env controller (IK + servo law) on C MuJoCo, same MJCF: placed upright within 2 cm,
    tracking tight."""
    obj = U.OBJECT_CASE1 if case == 1 else U.OBJECT_CASE2
    yaw = U.CASE1_YAW if case == 1 else U.CASE2_YAW
    env = UR3PickPlace(SceneConfig(object_pos=tuple(obj)))
    r = playback(env, _actions(U.pick_and_place(obj, yaw=yaw)))
    assert not r["nonfinite"]
    assert np.linalg.norm(r["object_pos"][-1] - U.PLACE_TARGET) < 0.02
    assert r["object_upright"][-1] > 0.985
    assert r["tcp_err"].mean() <= 5e-3 and r["tcp_err"].max() <= 15e-3  # measured 0.18 / 0.45 mm
    assert (np.abs(r["arm_force"]) <= np.array([56, 56, 28, 12, 12, 12]) + 1e-6).all()
    assert not r["shelf_contacts"].any()  # the demo clears the shelf's walls


def test_two_physics_sub_steps_per_control_step_still_place_by_friction():
    """The throughput lever ``env.timestep=0.004`` (2 sub-steps per 8 ms control step, half the
    physics): the case-1 demo in C MuJoCo still grasps, carries and places the cylinder, under
    a millimetre less precisely than at the MJCF's 2 ms (measured 1.1 against 0.3 mm; MJX at
    the trainer's contact cap: 1.2 against 0.4 mm)."""
    env = UR3PickPlace(SceneConfig(object_pos=tuple(U.OBJECT_CASE1), timestep=0.004))
    r = playback(env, _actions(U.pick_and_place(U.OBJECT_CASE1, yaw=U.CASE1_YAW)))
    assert not r["nonfinite"] and r["object_upright"][-1] > 0.985
    assert np.linalg.norm(r["object_pos"][-1] - U.PLACE_TARGET) < 3e-3
    assert r["tcp_err"].max() <= 1e-3  # measured 0.59 mm


def test_c_mujoco_playback_counts_the_arms_contacts_with_the_shelf(env):
    """The demo with its second half moved 6 cm to the right (-y, ramped in over 50 steps from
    55 % of the episode) drives the gripper into the shelf's right wall: measured 214 steps of
    contact and 132 mm of tracking error (the demo itself: none, 0.5 mm)."""
    actions = _actions(U.pick_and_place())
    steps = np.arange(len(actions))
    actions[:, 1] -= 0.06 * np.clip((steps - 0.55 * len(actions)) / 50, 0, 1)
    r = playback(env, actions)
    touching = np.nonzero(r["shelf_contacts"])[0]
    assert len(touching) > 50 and touching[0] > 0.55 * len(actions)
    assert r["tcp_err"].max() > 0.05  # the wall holds the arm back


def test_c_mujoco_playback_open_gripper_leaves_object_on_floor(env):
    r = playback(env, _actions(U.pick_and_place(), gripper=False))
    np.testing.assert_allclose(r["object_pos"][-1], U.OBJECT_CASE1, atol=0.01)
    assert np.linalg.norm(r["object_pos"][-1] - U.PLACE_TARGET) > 0.3


# ------------------------------------------------------------------------------- MJX


def _jit_rollout(env):
    def episode(key, actions):
        state = env.reset(key)

        def body(s, a):
            s = env.step(s, a)
            return s, (s.metrics, s.q_ref)

        return jax.lax.scan(body, state, actions)

    return _optimised(jax.jit(jax.vmap(episode)))


def _optimised(fn):
    """``fn`` compiled at XLA's default -O2 on its first call with each argument shape, whatever
    ``XLA_FLAGS`` says: the suite compiles at -O0 (tests/conftest.py), under which this MJX
    rollout ran 15 minutes."""
    compiled = {}

    def call(*args):
        shapes = tuple((a.shape, str(a.dtype)) for a in jax.tree.leaves(args))
        if shapes not in compiled:
            lowered = fn.lower(*args)
            options = {"xla_backend_optimization_level": 2}
            compiled[shapes] = lowered.compile(compiler_options=options)
        return compiled[shapes](*args)

    return call


@pytest.fixture(scope="module")
def mjx_rollout(env):
    """jit(vmap(reset + scan(step))) over episodes; compiled once, reused by the MJX tests."""
    return _jit_rollout(env)


def test_contact_cap_sizes_the_mjx_contact_and_constraint_arrays():
    from mujoco import mjx

    full = mjx.make_data(UR3PickPlace().mjx_model)
    capped = mjx.make_data(UR3PickPlace(SceneConfig(max_contact_points=16)).mjx_model)
    assert full._impl.contact.dist.shape[-1] == 158 and capped._impl.contact.dist.shape[-1] == 16
    assert capped._impl.efc_J.shape[0] < full._impl.efc_J.shape[0] // 4
    with pytest.raises(ValueError, match="max_contact_points must be -1"):
        UR3PickPlace(SceneConfig(max_contact_points=0))


def test_pair_cap_and_solver_iterations_reach_the_model():
    """The broad-phase pair cap culls non-plane pairs per type group (4 kept of the 20
    capsule-box, 15 box-box and 8 box-mesh pairs: 158 -> 66 slots); the solver keys override
    the MJCF's iterations, ``timestep`` its step (and so the sub-steps per control step);
    nonsense values are refused by name."""
    from mujoco import mjx

    env = UR3PickPlace(SceneConfig(max_geom_pairs=4, solver_iterations=3, ls_iterations=4))
    assert mjx.make_data(env.mjx_model)._impl.contact.dist.shape[-1] == 66
    assert (env.mj_model.opt.iterations, env.mj_model.opt.ls_iterations) == (3, 4)
    default = UR3PickPlace().mj_model.opt
    assert (default.iterations, default.ls_iterations) == (5, 8)
    halved = UR3PickPlace(SceneConfig(timestep=0.004))
    assert (halved.mj_model.opt.timestep, halved.n_substeps) == (0.004, 2)
    assert UR3PickPlace().n_substeps == 4
    with pytest.raises(ValueError, match="timestep must be 0"):
        UR3PickPlace(SceneConfig(timestep=-0.002))
    with pytest.raises(
        ValueError,
        match=r"env.ctrl_dt 0.008 is not a multiple of the physics time step 0.003 \(env.timestep",
    ):
        UR3PickPlace(SceneConfig(timestep=0.003))
    with pytest.raises(ValueError, match="max_geom_pairs must be -1"):
        UR3PickPlace(SceneConfig(max_geom_pairs=-3))
    with pytest.raises(ValueError, match="solver_iterations must be 0"):
        UR3PickPlace(SceneConfig(solver_iterations=-1))
    with pytest.raises(ValueError, match=r"env.impl must be one of \('auto', 'jax', 'warp'\)"):
        UR3PickPlace(SceneConfig(impl="cuda"))
    with pytest.raises(ValueError, match="env.warp_worlds must be >= 1: 32 / 0 / 1"):
        UR3PickPlace(SceneConfig(impl="warp", warp_njmax=0))


def test_mjx_warps_shared_contact_buffer_is_sized_for_the_trainers_batch():
    """MuJoCo Warp's contact slots are one buffer for the whole batch: the pick-and-place
    trainer sizes it for every seed's episodes and greedy lane, or its evaluation's (four
    policies stepped together); MJX-JAX's per-episode buffers are left alone."""
    from hdmpjax.envs import for_batch
    from hdmpjax.training.pickplace import PickPlaceConfig, env_config

    warp = dataclasses.replace(PickPlaceConfig().env, impl="warp")
    cfg = dataclasses.replace(PickPlaceConfig(), env=warp)
    assert env_config(cfg).warp_worlds == cfg.seeds * (cfg.train.num_envs + 1)
    evaluation = dataclasses.replace(cfg, eval_episodes=64)  # 4 x 5 x 64 > 5 x 129
    assert env_config(evaluation).warp_worlds == 4 * cfg.seeds * 64
    assert env_config(PickPlaceConfig()).warp_worlds == 1
    assert for_batch(SceneConfig(impl="warp", warp_worlds=8), 4).warp_worlds == 8


@pytest.mark.mjx
def test_mjx_env_short_vmapped_rollout(env, mjx_rollout):
    """2 episodes x 40 control steps (0.32 s) of the case-1 demo: finite, tracked, IK unclamped,
    object still."""
    acts = jnp.asarray(_actions(U.pick_and_place())[:40])
    keys = jax.random.split(jax.random.PRNGKey(0), 2)
    state, (metrics, q_ref) = mjx_rollout(keys, jnp.stack([acts, acts]))
    assert state.data.qpos.shape == (2, env.mj_model.nq)
    assert float(metrics["nonfinite"].max()) == 0.0
    assert float(metrics["ik_clamped"].max()) == 0.0
    assert float(metrics["tcp_err"].max()) < 5e-3
    np.testing.assert_allclose(
        np.asarray(metrics["object_pos"][:, -1]), [U.OBJECT_CASE1] * 2, atol=2e-3
    )
    assert float(metrics["on_shelf"].max()) == 0.0
    # vmap == separate episodes with the same inputs
    np.testing.assert_allclose(np.asarray(q_ref[0]), np.asarray(q_ref[1]), atol=1e-6)


@pytest.mark.mjx
@pytest.mark.slow
@pytest.mark.parametrize("max_contact_points", [-1, 16])
def test_mjx_env_full_case1_playback(env, mjx_rollout, max_contact_points):
    """Full case-1 demo in MJX: grasped during transport, placed upright within 2 cm; open
    gripper: stays. Also with MJX's contact cap of 16 (docs/PHYSICS.md)."""
    if max_contact_points != -1:
        capped = UR3PickPlace(SceneConfig(max_contact_points=max_contact_points))
        mjx_rollout = _jit_rollout(capped)
    demo = U.pick_and_place()
    acts = jnp.stack([jnp.asarray(_actions(demo)), jnp.asarray(_actions(demo, gripper=False))])
    _, (metrics, _) = mjx_rollout(jax.random.split(jax.random.PRNGKey(1), 2), acts)
    err = np.asarray(metrics["tcp_err"][0])
    assert err.mean() <= 5e-3 and err.max() <= 15e-3
    assert float(metrics["on_shelf"][0, -1]) == 1.0
    assert float(metrics["nonfinite"].max()) == 0.0
    transport = (demo.time > 6.0) & (demo.time < 9.0)
    assert float(np.asarray(metrics["grasped"][0])[transport].mean()) > 0.9
    np.testing.assert_allclose(np.asarray(metrics["object_pos"][1, -1]), U.OBJECT_CASE1, atol=0.01)
    assert float(metrics["on_shelf"][1, -1]) == 0.0
