"""The ``improve`` (V-A) experiment's pieces: eq. 5 reward, time to goal, a tiny run."""

import json

import jax.numpy as jnp
import numpy as np

from hdmpjax.overrides import apply_overrides
from hdmpjax.tasks.reach import ReachTask, time_to_goal
from hdmpjax.training.reach import ReachConfig, run_reach


def test_reward_prefers_the_shorter_path_to_the_same_end():
    task = ReachTask(num_steps=2, dt=0.1, segment_ends=(2,))
    goal = jnp.zeros(3)
    slow = task.reward(goal, 1, jnp.ones(3), jnp.array([0.1, 0.0, 0.0]))
    fast = task.reward(goal, 1, jnp.ones(3), jnp.array([1.0, 0.0, 0.0]))
    assert float(slow) > float(fast)
    # terminal: -10 |x - g| at the last step only
    np.testing.assert_allclose(
        float(task.reward(goal, 2, jnp.array([0.3, 0.4, 0.0]), jnp.zeros(3))), -5.0, atol=1e-5
    )


def test_time_to_goal_is_when_the_path_stays_inside():
    path = np.array([[0.0], [0.5], [0.995], [1.2], [1.0], [1.001]])
    assert time_to_goal(path, np.array([1.0]), 0.1, 0.01) == 0.4
    assert time_to_goal(path[:4], np.array([1.0]), 0.1, 0.01) == float("inf")


def test_rl_shortens_the_poor_demo_and_still_arrives(tmp_path):
    """V-A without physics, 16 episodes x 30 iterations (~35 s on 2 cores): the pre-trained DMP
    replays the 0.459 m detour; RL moves its corners and the paper's (g - x0) scaling shrinks each
    option with them, so the path gets at least 20 % shorter and still ends within 1 cm (seeds
    0-2: 0.285 / 0.330 / 0.292 m, 2.6-3.9 mm)."""
    cfg = apply_overrides(
        ReachConfig(),
        [
            "seeds=1",
            "physics=False",
            "goal_copies=2",
            "train.num_envs=16",
            "train.iterations=30",
            "train.iterations_per_chunk=30",
            "train.sub_buffer=20000",
            "train.meta_buffer=2000",
        ],
    )
    summary = run_reach(cfg, tmp_path)
    demo = summary["demo"]["path_length_m"][0]
    pretrained, learned = summary["pretrained"], summary["learned"]
    assert abs(pretrained["path_length_m"][0] - demo) < 0.1 * demo  # seeds 0-2: 0.459-0.424 m
    assert learned["path_length_m"][0] < 0.8 * min(demo, pretrained["path_length_m"][0])
    assert learned["final_dist_m"][0] < 0.01
    assert json.loads((tmp_path / "summary.json").read_text())["learned"] == learned
    assert (summary["iterations"], summary["actor_iterations"]) == (30, 20)  # actor_delay 10
    assert (tmp_path / "trajectories.npz").exists()


def test_tiny_generalize_run_moves_the_goal_toward_a_new_target(tmp_path):
    """Without physics, 30 iterations bring the DMP from ~6 cm to within 2 cm of a new target."""
    from hdmpjax.training.generalize import GeneralizeConfig, run_generalize

    cfg = apply_overrides(
        GeneralizeConfig(),
        [
            "seeds=1",
            "physics=False",
            "pretrain_iters=3000",
            "goal_copies=1",
            "train.num_envs=4",
            "train.iterations=30",
            "train.iterations_per_chunk=30",
            "train.actor_delay=5",
            "train.sub_buffer=20000",
            "train.meta_buffer=1000",
            "targets=((0.27, -0.25, 0.22),)",
        ],
    )
    summary = run_generalize(cfg, tmp_path)["targets"]["P1"]
    assert summary["pretrained_dist_m"] > 0.05
    assert summary["final_dist_m"][0] < 0.02


def test_replay_plays_a_reference_through_the_arm_and_measures_it():
    """``studies/replay_reach.py``.s replay: the first 100 steps of the detour demo, sent to
    the env's IK and servos in C MuJoCo, are tracked within 1 mm and keep their length."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments" / "studies"))
    from replay_reach import replay

    from hdmpjax.demo import ur3_demos
    from hdmpjax.envs.ur3_pickplace import UR3PickPlace

    demo = ur3_demos.detour_reach(0)
    reference = np.asarray(demo.position[:101])
    report = replay(UR3PickPlace(), reference, np.asarray(demo.orientation[0]))
    assert report["tracking_error_max_m"] < 1e-3 and not report["nonfinite"]
    assert abs(report["tracked_path_m"] - report["reference_path_m"]) < 2e-3
    assert report["reference_path_m"] > 0.05  # the arm moved


def test_option_lengths_split_a_path_at_the_option_boundaries():
    """``studies/reach_tracking_check.py``: per-option lengths add up to the path length."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments" / "studies"))
    from reach_tracking_check import option_lengths

    from hdmpjax.geometry import path_length

    x = np.array([0.0, 1.0, 3.0, 6.0, 10.0])  # steps of 1, 2, 3, 4 along x
    paths = np.stack([x, np.zeros(5), np.zeros(5)], axis=-1)[None]
    np.testing.assert_allclose(option_lengths(paths, (1, 3, 4)), [[1.0, 5.0, 4.0]])
    rng = np.random.default_rng(0)
    walk = np.cumsum(rng.normal(size=(2, 401, 3)), axis=1)
    lengths = option_lengths(walk, (125, 275, 400))
    np.testing.assert_allclose(lengths.sum(1), [path_length(w) for w in walk], rtol=1e-6)
