"""Experiment ``pickplace``: paper sec. V-C case 1, Figs. 8-11 (the default ``make train``).

The default budget is a GPU one. Without a GPU and without ``--set`` overrides,
``experiments/train.py`` runs ``CPU_PRESET`` instead: a tiny run that shows the pipeline
working end to end (MJX on CPU steps a few hundred physics steps per second); its numbers
mean nothing.
"""

from hdmpjax.training.pickplace import PickPlaceConfig

CPU_PRESET = [
    "seeds=1",
    "pretrain_iters=20000",
    "eval_episodes=1",
    "train.num_envs=1",
    "train.iterations=1",
    "train.iterations_per_chunk=1",
    "train.sub_updates=4",
    "train.meta_updates=4",
    "train.sub_buffer=4000",
    "train.time_limit_s=0",
]


def config() -> PickPlaceConfig:
    return PickPlaceConfig()
