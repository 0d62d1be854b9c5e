"""``studies/pickplace_landscape.py``: the case-1 DMP replayed with moved via-point goals.

Checks the three facts the note on the case-1 path rests on (docs/BENCHMARKS.md, "The case-1 path"):
the options with the demo's own forcing terms and goals give back the demo; under ``unscaled``
moving the lifted and before-shelf goals towards the shortcut makes the path longer, under the
paper's eq. 1 shorter; and such a shorter path still places the cylinder in C MuJoCo.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments" / "studies"))
import pickplace_landscape as landscape  # noqa: E402

from hdmpjax.envs.ur3_cplayback import place_reference  # noqa: E402
from hdmpjax.envs.ur3_pickplace import UR3PickPlace  # noqa: E402
from hdmpjax.geometry import path_length  # noqa: E402
from hdmpjax.training.hrl_config import DMPConfig  # noqa: E402
from hdmpjax.training.pickplace import PickPlaceConfig, demonstration, env_config  # noqa: E402


def _case(formulation: str):
    cfg = PickPlaceConfig(physics=False, dmp=DMPConfig(formulation=formulation))
    demo = demonstration(cfg)
    return cfg, demo, demo[np.array(cfg.task.segment_ends)]


def _path(positions: np.ndarray) -> float:
    return path_length(positions[:, :3])


@pytest.mark.parametrize("formulation", ["unscaled", "paper", "rotated"])
def test_the_demo_goals_and_forcing_terms_give_back_the_demo(formulation):
    cfg, demo, goals = _case(formulation)
    positions, terms = landscape.replay(cfg, demo, goals)
    np.testing.assert_allclose(positions, demo, atol=1e-6)  # measured 6e-8
    assert abs(terms["grasp"]) < 1e-4 and abs(terms["release"]) < 1e-4


def test_moving_the_via_points_shortens_the_path_only_under_eq1_scaling():
    for formulation, shorter in (("unscaled", False), ("paper", True)):
        cfg, demo, goals = _case(formulation)
        positions, _ = landscape.replay(cfg, demo, landscape.moved_goals(goals, 0.25, 0.6))
        if shorter:
            assert _path(positions) < _path(demo) - 0.15  # measured 1.122 vs 1.303 m
        else:
            assert _path(positions) > _path(demo) + 0.05  # measured 1.415 m


def test_a_shorter_path_still_places_the_cylinder_in_c_mujoco():
    """Lifted point 10 % and before-shelf point 30 % along the shortcut (that point then stays in
    front of the shelf's opening; at 45 % the arm meets the side wall, 3-4 cm off its reference)."""
    cfg, demo, goals = _case("paper")
    positions, _ = landscape.replay(cfg, demo, landscape.moved_goals(goals, 0.1, 0.3))
    result = place_reference(UR3PickPlace(env_config(cfg)), positions)
    assert result["placed"] and result["object_to_target_m"] < 0.005  # measured 0.4 mm
    assert result["tracking_error_max_m"] < 2e-3  # measured 0.5 mm
    assert result["tracked_path_m"] < _path(demo) - 0.08  # measured 1.206 vs 1.303 m
