"""Pick-and-place without physics: a fast study of eq. 7's path and goal terms (not a result).

Apart from ``test_pickplace.py`` so that xdist's ``loadfile`` does not put it behind that
file's long MJX run.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from test_pickplace import CPU

from hdmpjax.overrides import apply_overrides
from hdmpjax.training.pickplace import PickPlaceConfig, run_pickplace


@pytest.mark.slow
def test_kinematic_pickplace_measures_the_path_but_not_success(tmp_path):
    """``physics=False``: the DMP's output is the pose (no MJX), so the run is fast, the object
    counts as held (the hold term is 0) and success is reported as not measured (NaN)."""
    # task.length_unit=1: the critic check's numbers below are eq. 7 in metres;
    # unscaled DMPs: a 20k-step fit under the default `rotated` ends the cylinder 2.8 cm from the
    # target in this replay (not placed; 100k steps on the GPU, 30k placed it)
    overrides = [*CPU, "physics=False", "pretrain_iters=20000", "task.length_unit=1.0"]
    overrides += ["dmp.formulation=unscaled"]
    cfg = apply_overrides(PickPlaceConfig(), overrides)
    summary = run_pickplace(cfg, tmp_path)
    assert np.isnan(summary["success_rate"]) and summary["reward_terms"]["hold"] == 0.0
    assert summary["tracking_error_max_m"] == 0.0  # measured = the DMP's own output
    assert abs(summary["learned_path_length_m"] / summary["demo_path_length_m"] - 1) < 0.1
    # The same run's references on physics (experiments/studies/replay_pickplace.py): the arm tracks
    # them and both (one iteration apart) place the cylinder.
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments" / "studies"))
    from replay_pickplace import replay_run

    report = replay_run(tmp_path)
    assert len(report["seeds"]) == cfg.seeds
    replay = summary["replay"]  # the run's own check (replay_check): the same C MuJoCo replay
    assert replay["placed"] == cfg.seeds and replay["placed_per_seed"] == [
        row["learned"]["placed"] for row in report["seeds"]
    ]
    for row in report["seeds"]:
        for r in (row["pretrained"], row["learned"]):
            assert r["tracking_error_max_m"] < 0.02  # measured 11 mm (a 20k-step fit)
            assert r["placed"] and r["object_to_target_m"] < 0.01  # measured 3.1 / 3.4 mm
    # The meta-critic check on the same run (studies/pickplace_critic_check.py): the greedy
    # goals given back replay the greedy episode, and eq. 7's control term (the path's pull) is
    # a small part of the true goal gradient next to the grasp term's.
    from pickplace_critic_check import check_run

    check = json.loads(json.dumps(check_run(tmp_path, cfg)))  # as critic_check.json holds it
    for row in check["seeds"]:
        assert row["replay_error"] < 1e-4
        control = np.linalg.norm(row["term_grad"]["control"], axis=-1)
        assert np.all(control < 0.05)  # measured 0.004-0.010 return per metre
        grasp = np.linalg.norm(row["term_grad"]["grasp"][0])
        assert grasp > 20 * control[0]  # measured 4.8-6.1 against 0.008-0.010
        assert np.all(np.isfinite(row["critic_grad"]))
    # --lines: G along each goal axis, whose +-5 mm points are the check's own central difference
    # (the two read the Monte-Carlo meta rewards the same way: as the returns-to-go they are)
    from pickplace_critic_check import LINE_OFFSETS, lines_run

    g_line, q_line = lines_run(tmp_path, cfg)
    dims = np.shape(check["seeds"][0]["true_grad"])
    assert g_line.shape == q_line.shape == (*dims, len(LINE_OFFSETS))
    centre = LINE_OFFSETS.index(0.0)
    np.testing.assert_array_equal(g_line[..., centre], 0.0)
    central = (g_line[..., centre + 1] - g_line[..., centre - 1]) / 0.01
    np.testing.assert_allclose(central, check["seeds"][0]["true_grad"], rtol=1e-3, atol=1e-3)
