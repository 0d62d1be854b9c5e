"""Configs are checked before anything compiles or writes: goals outside the UR3's reach."""

import numpy as np
import pytest

from hdmpjax.demo import ur3_demos
from hdmpjax.envs.ur3_pickplace import UR3PickPlace
from hdmpjax.overrides import apply_overrides
from hdmpjax.robot.reach import UnreachableGoal, check_reachable
from hdmpjax.training.generalize import GeneralizeConfig, run_generalize


def test_the_papers_targets_are_reachable_and_a_far_goal_is_named():
    demo = ur3_demos.initial_reach()
    home = UR3PickPlace().home_q
    cfg = GeneralizeConfig()
    check_reachable({f"P{k}": t for k, t in enumerate(cfg.targets)}, demo.orientation[-1], home)
    with pytest.raises(UnreachableGoal, match=r"goal far at \[0.9, 0.0, 0.2\] m is outside"):
        check_reachable({"far": (0.9, 0.0, 0.2)}, demo.orientation[-1], home)
    with pytest.raises(UnreachableGoal, match="3 finite numbers"):
        check_reachable({"bad": (0.2, np.nan, 0.2)}, demo.orientation[-1], home)


def test_generalize_to_an_unreachable_target_fails_before_writing_anything(tmp_path):
    cfg = apply_overrides(GeneralizeConfig(), ["targets=((0.25, -0.3, 0.22), (0.0, 0.0, 0.95))"])
    out = tmp_path / "run"
    with pytest.raises(UnreachableGoal, match="goal P2 at"):
        run_generalize(cfg, out)
    assert not out.exists()


@pytest.mark.parametrize(
    "experiment, sets",
    [
        ("pickplace", ["physics=False", "train.num_envs=4"]),
        ("improve", ["train.num_envs=16"]),
        ("viapoint", ["train.num_envs=64"]),
    ],
)
def test_a_sub_buffer_too_small_for_one_iteration_is_named_before_writing_anything(
    tmp_path, experiment, sets
):
    """Every HRL experiment names the two keys when one iteration's transitions (``num_envs``
    x ``task.num_steps``: 5400 / 6400 / 6400) overflow the buffer, before a directory exists."""
    from hdmpjax import cli

    out = tmp_path / "run"
    args = [a for s in [*sets, "train.sub_buffer=4000"] for a in ("--set", s)]
    with pytest.raises(SystemExit) as err:
        cli.main(["train", experiment, *args, "--out", str(out)])
    assert str(err.value.code).startswith("error: train.sub_buffer=4000 cannot take one iteration")
    assert not out.exists()


def test_an_optional_key_takes_none_or_its_type_and_names_anything_else():
    """``pretrain_lr_end: float | None`` (default 1e-6 in pickplace) can be set back to None
    (a constant step size); ``env.object_pos`` (default None) takes a tuple or a list."""
    from hdmpjax import registry
    from hdmpjax.overrides import ConfigError

    assert registry.load("pickplace", ["pretrain_lr_end=None"])[1].pretrain_lr_end is None
    cfg = registry.load("pickplace", ["pretrain_lr_end=None", "pretrain_lr_end=1e-5"])[1]
    assert cfg.pretrain_lr_end == 1e-5
    pos = registry.load("pickplace", ["env.object_pos=[0.3, -0.2, 0.03]"])[1].env.object_pos
    assert pos == (0.3, -0.2, 0.03)
    with pytest.raises(ConfigError, match="pretrain_lr_end must be float"):
        registry.load("pickplace", ["pretrain_lr_end=fast"])
    with pytest.raises(ConfigError, match="env.object_pos must be tuple or None"):
        registry.load("pickplace", ["env.object_pos=3"])


@pytest.mark.parametrize(
    "experiment, key, message",
    [
        ("pickplace", "env.timestep=0.003", "env.ctrl_dt 0.008 is not a multiple of the physics"),
        ("pickplace_pibb", "env.timestep=0.003", "env.ctrl_dt 0.008 is not a multiple"),
        ("pickplace_cmaes", "env.impl=cuda", "env.impl must be one of ('auto', 'jax', 'warp')"),
        ("pickplace_case2", "env.max_contact_points=0", "max_contact_points must be -1"),
    ],
)
def test_a_scene_no_env_can_have_is_named_before_writing_anything(
    tmp_path, experiment, key, message
):
    """The pick-and-place experiments and their baselines build the scene's model (not the MJX
    one) in their config check: a bad ``env`` key ends ``hdmpjax train`` with its name, no
    traceback and no run directory."""
    from hdmpjax import cli

    out = tmp_path / "run"
    with pytest.raises(SystemExit) as err:
        cli.main(["train", experiment, "--set", key, "--out", str(out)])
    assert str(err.value.code).startswith(f"error: {message}")
    assert not out.exists()
