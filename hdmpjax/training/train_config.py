"""The budget of one training run (``TrainConfig``): episodes per iteration, iterations and
their compiled chunks, updates, replay capacities, the wall budget and the exploration decay."""

from __future__ import annotations

import dataclasses

from hdmpjax.overrides import ConfigError, added_key


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Budget of one training run (one seed)."""

    num_envs: int = 32
    """Episodes run in parallel per iteration."""
    iterations: int = 150
    """Training iterations (one batch of episodes each)."""
    iterations_per_chunk: int = 50
    """Iterations per compiled call; the host logs and checkpoints between calls. A smaller
    ``iterations`` shrinks the chunk to it (``chunk_iterations``); an ``iterations`` that is not
    a multiple of the chunk is rounded up to whole chunks (``total_iterations``,
    ``budget_note``)."""
    sub_updates: int = 16
    """Sub-controller gradient steps per iteration."""
    meta_updates: int = 16
    """Meta-controller gradient steps per iteration."""
    actor_delay: int = 10
    """Iterations of critic-only training before the actors move (protects the pre-training)."""
    sub_buffer: int = 200_000
    """Capacity of the sub-controller replay buffer."""
    meta_buffer: int = 20_000
    """Capacity of the meta-controller replay buffer."""
    checkpoint_every: int = added_key(1, since="2026-12-22")
    """Chunks between checkpoints (1: after every chunk). The chunk a run ends on (its
    iterations done, its budget or a signal stopping it) is always saved; a resume continues
    from the last checkpoint and trains the chunks after it again, bit-identically. With
    one-iteration chunks it lets a wall budget stop within an iteration of its limit without a
    save per iteration."""
    keep_checkpoints: int = 3
    """Checkpoints kept (the newest); the best by greedy return is kept apart."""
    time_limit_s: float = 0.0
    """Wall budget [s] of an agent's training, counted from the start of its pre-training
    (compile included; 0: no limit). A chunk is not started when, by the last chunk's duration,
    it would end past the budget; the run then goes on to its final evaluation and figures
    (which come on top: on the H100 about 1-2 minutes for pickplace) and the summary says how
    many iterations ran."""
    final_noise: float = 0.25
    """Exploration noise at the last iteration, as a fraction of the first (linear decay)."""
    devices: int = added_key(0, since="2026-12-24")
    """Local devices the episodes of an iteration are spread over (0: as many as divide
    ``num_envs``, all for a power-of-two batch; 1: one). Each runs ``num_envs / devices`` of
    them; the rest of the chunk is replicated, so the run is the one-device run
    (``training.devices``) and a resume may change it."""

    def __post_init__(self):
        positive = ("num_envs", "iterations", "iterations_per_chunk", "sub_buffer", "meta_buffer")
        for name in (*positive, "keep_checkpoints", "checkpoint_every"):
            if getattr(self, name) < 1:
                raise ConfigError(f"train.{name} must be >= 1, got {getattr(self, name)}")
        for name in ("sub_updates", "meta_updates", "actor_delay", "time_limit_s", "devices"):
            if getattr(self, name) < 0:
                raise ConfigError(f"train.{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.final_noise <= 1.0:
            raise ConfigError(f"train.final_noise must be in [0, 1], got {self.final_noise}")

    @property
    def chunk_iterations(self) -> int:
        """Iterations per compiled call: ``min(iterations_per_chunk, iterations)``."""
        return min(self.iterations_per_chunk, self.iterations)

    @property
    def num_chunks(self) -> int:
        """Compiled calls of a full run: ``iterations / chunk_iterations``, rounded up."""
        return -(-self.iterations // self.chunk_iterations)

    @property
    def total_iterations(self) -> int:
        """Iterations a full run trains: ``num_chunks * chunk_iterations`` (>= ``iterations``)."""
        return self.num_chunks * self.chunk_iterations

    def budget_note(self) -> str | None:
        """One line saying that ``iterations`` is rounded up to whole chunks; None if it is not.

        Not raised at construction: overrides are applied one key at a time, so
        ``train.iterations`` and ``train.iterations_per_chunk`` may disagree on the way.
        """
        if self.total_iterations == self.iterations:
            return None
        return (
            f"train.iterations={self.iterations} is not a multiple of "
            f"train.iterations_per_chunk={self.iterations_per_chunk}: {self.total_iterations} "
            f"iterations run ({self.num_chunks} chunks of {self.chunk_iterations})"
        )
