"""Experiment ``pickplace_cmaes``: the CMA-ES (evosax 0.3.2) baseline
of ``pickplace``.

The options' goal positions and RBF forcing weights are searched from the demo's fit, with
``pickplace``'s env, reward (eq. 7) and evaluation: 128 episodes per iteration x 30 iterations,
5 seeds, the 'rotated' DMP, wide via-point / narrow point-goal exploration and
CMA-ES's initial step sigma0 0.5 (``hdmpjax.training.blackbox``; measured without physics in
docs/BASELINES_CPU.md). Without a GPU and without ``--set`` overrides ``experiments/train.py``
runs ``CPU_PRESET``: a tiny run that shows the pipeline end to end; its numbers mean nothing.
"""

from pickplace_pibb import CPU_PRESET  # noqa: F401  (the same tiny CPU run)

from hdmpjax.training.blackbox import BlackBoxConfig, PickPlaceBlackBoxConfig


def config() -> PickPlaceBlackBoxConfig:
    return PickPlaceBlackBoxConfig(blackbox=BlackBoxConfig(method="cmaes", sigma0=0.5))
