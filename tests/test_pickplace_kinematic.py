"""Pick-and-place without physics: a fast study of eq. 7's path and goal terms (not a result).

Apart from ``test_pickplace.py`` so that xdist's ``loadfile`` does not put it behind that
file's long MJX run.
"""

import numpy as np
from test_pickplace import CPU

from hdmpjax.overrides import apply_overrides
from hdmpjax.training.pickplace import PickPlaceConfig, run_pickplace


def test_kinematic_pickplace_measures_the_path_but_not_success(tmp_path):
    """``physics=False``: the DMP's output is the pose (no MJX), so the run is fast, the object
    counts as held (the hold term is 0) and success is reported as not measured (NaN)."""
    cfg = apply_overrides(PickPlaceConfig(), [*CPU, "physics=False", "pretrain_iters=20000"])
    summary = run_pickplace(cfg, tmp_path)
    assert np.isnan(summary["success_rate"]) and summary["reward_terms"]["hold"] == 0.0
    assert summary["tracking_error_max_m"] == 0.0  # measured = the DMP's own output
    assert abs(summary["learned_path_length_m"] / summary["demo_path_length_m"] - 1) < 0.1
