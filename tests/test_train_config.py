"""The training budget: a chunk never runs more iterations than ``train.iterations`` asks for."""

import jax
import pytest

from hdmpjax.demo.generators import viapoint_line
from hdmpjax.overrides import ConfigError, apply_overrides
from hdmpjax.training.builder import make_run
from hdmpjax.training.train import TrainConfig
from hdmpjax.training.viapoint import ViaPointConfig


@pytest.mark.parametrize(
    ("iterations", "per_chunk", "chunk", "chunks", "total"),
    [(1, 50, 1, 1, 1), (150, 50, 50, 3, 150), (50, 50, 50, 1, 50), (7, 2, 2, 4, 8)],
)
def test_chunk_shrinks_to_the_budget_and_rounds_up_to_whole_chunks(
    iterations, per_chunk, chunk, chunks, total
):
    cfg = TrainConfig(iterations=iterations, iterations_per_chunk=per_chunk)
    assert (cfg.chunk_iterations, cfg.num_chunks, cfg.total_iterations) == (chunk, chunks, total)
    assert (cfg.budget_note() is None) == (total == iterations)


def test_the_rounding_is_named_with_both_keys():
    note = TrainConfig(iterations=7, iterations_per_chunk=2).budget_note()
    assert note == (
        "train.iterations=7 is not a multiple of train.iterations_per_chunk=2: "
        "8 iterations run (4 chunks of 2)"
    )


def test_overrides_in_either_order_give_the_same_budget():
    sets = ["train.iterations=75", "train.iterations_per_chunk=25"]
    a = apply_overrides(ViaPointConfig(), sets).train
    b = apply_overrides(ViaPointConfig(), sets[::-1]).train
    assert a == b and (a.chunk_iterations, a.num_chunks) == (25, 3)
    with pytest.raises(ConfigError, match="train.iterations_per_chunk must be >= 1"):
        TrainConfig(iterations_per_chunk=0)


def test_a_one_iteration_budget_compiles_a_one_iteration_chunk():
    """iterations=1 with the default 50 per chunk: the chunk's metrics have one iteration."""
    cfg = apply_overrides(
        ViaPointConfig(),
        ["seeds=1", "pretrain_iters=2", "goal_copies=1", "train.num_envs=2", "train.iterations=1"],
    )
    assert cfg.train.iterations_per_chunk == 50
    _, init, chunk, _ = make_run(cfg, viapoint_line(0).position, hierarchical=True)
    keys = jax.random.split(jax.random.PRNGKey(0), cfg.seeds)
    states = jax.eval_shape(init, keys)[0]
    _, metrics = jax.eval_shape(chunk, states)
    assert {leaf.shape for leaf in jax.tree_util.tree_leaves(metrics)} == {(1, 1)}
