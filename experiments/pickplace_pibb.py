"""Experiment ``pickplace_pibb``: the PI^BB baseline of ``pickplace``
(reward-weighted averaging; Stulp & Sigaud 2012).

The options' goal positions and RBF forcing weights are searched from the demo's fit, with
``pickplace``'s env, reward (eq. 7) and evaluation: 128 episodes per iteration x 30 iterations,
5 seeds, the 'rotated' DMP, wide via-point / narrow point-goal exploration and
PI^BB's eliteness h 10 (``hdmpjax.training.blackbox``; measured without physics in
docs/BASELINES_CPU.md). Without a GPU and without ``--set`` overrides ``experiments/train.py``
runs ``CPU_PRESET``: a tiny run that shows the pipeline end to end; its numbers mean nothing.
"""

from hdmpjax.training.blackbox import BlackBoxConfig, PickPlaceBlackBoxConfig

CPU_PRESET = [
    "seeds=1",
    "eval_episodes=1",
    "train.num_envs=2",
    "train.iterations=1",
    "train.iterations_per_chunk=1",
]


def config() -> PickPlaceBlackBoxConfig:
    return PickPlaceBlackBoxConfig(blackbox=BlackBoxConfig(method="pibb"))
