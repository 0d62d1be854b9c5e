"""The hyperparameters of one actor-critic learner (``ddpg.DDPG``): the paper author's DDPG
settings, the TD3 safeguards (Fujimoto et al. 2018) and the levers measured on pick-and-place
(docs/BENCHMARKS.md). A plain dataclass, so configs load without importing JAX or optax."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters of one actor-critic learner (defaults: the paper author's DDPG settings)."""

    gamma: float = 0.99
    """Discount per transition."""
    actor_lr: float = 1e-4
    """Adam learning rate of the actor."""
    actor_decay_steps: int = 0
    """> 0: the actor's rate follows a cosine from ``actor_lr`` to a tenth of it over this many
    actor updates, then stays there (0: constant). Meant for goals that eq. 7 prices by their
    distance (kinked at the point: the policy gradient has the same size on either side, so at a
    constant rate a goal can step across it); on pick-and-place it was within the runs' spread
    (docs/BENCHMARKS.md), so it is off by default."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic."""
    critic_weight_decay: float = 0.0
    """Decoupled weight decay of the critic (the author's L2 was 1e-2)."""
    soft_update: float = 0.01
    """Polyak coefficient rho of the target networks."""
    batch_size: int = 256
    """Transitions per gradient step."""
    max_grad_norm: float = 10.0
    """Global-norm clip of both gradients."""
    twin_critics: bool = True
    """Clipped double-Q (TD3, Fujimoto et al. 2018): bootstrap from the smaller of two critics."""
    target_noise: float = 0.2
    """TD3 target-policy smoothing: std of the noise on pi'(o'), relative to the actor's out_std."""
    target_noise_clip: float = 0.5
    """Clip of that noise, relative to out_std."""
    noise_unit: float = 0.0
    """> 0: the target noise and its clip are in these action units instead of the actor's
    out_std. The meta-actor's out_std is the spread of the goals over all options (0.07-0.22 m
    in pick-and-place), so relative to it the smoothing is 2-4x the centimetre goal exploration
    and the bootstrap blurs goals over ~4-10 cm (its clip)."""
    prior_weight: float = 0.0
    """Weight of a proximal term ``mean |(pi - pi_0) / out_std|^2`` that keeps the actor near its
    pre-trained policy ``pi_0`` (0: plain DPG). The critic's gradient per step is noisy; without
    the term the forcing-term actor drifted off the demonstration within a few hundred updates."""
    prior_axes: tuple[float, ...] = ()
    """Factors of the proximal term per leading action dimension (empty: 1 for every one; the
    dimensions past the tuple keep 1): ``sum_d c_d ((pi - pi_0) / out_std)_d^2``. A goal's
    height can be held harder than its horizontal position (pick-and-place's meta: ``(1, 1,
    100)``; docs/BENCHMARKS.md, "the via-points free in x-y, held in height")."""
    trust_weight: float = 0.0
    """Weight of a trust-region term ``mean |(pi - pi') / out_std|^2`` to the target actor
    ``pi'`` (the Polyak average of the last ~``1 / soft_update`` actors; 0: off). Where
    ``prior_weight`` holds the actor near the pre-trained policy, this holds each step near the
    recent actors, whose neighbourhood the exploring episodes in the buffer cover: a goal may
    travel far over many iterations but not leave its critic's data in one (cf. the proximal
    steps of TRPO / PPO, Schulman et al. 2015, 2017, for a deterministic actor)."""
    normalize_q: bool = False
    """Divide the actor's Q term by the batch's mean |Q| (no gradient through it), as TD3+BC does
    (Fujimoto & Gu 2021, eq. 3: lambda = alpha / mean|Q|): the pull of the critic then no longer
    grows with the return's scale, which jumps by 10^3 when an episode drops the object, and
    ``prior_weight`` keeps one meaning across tasks."""
    residual_critic: bool = False
    """The critic sees the action as its deviation from the pre-trained actor's,
    ``Q(o, a - pi_0(a_o))`` (standardised like its other inputs, so by the exploration noise):
    the same function class, re-parametrised. With absolute actions the meta-critic's goal
    input is standardised by the spread of the goals over all options (tens of cm), so the
    centimetre-scale exploration around each option's goal is a few hundredths of a unit, and
    its action gradient came out 10x smaller than the true one and in the wrong direction. With
    this and ``noise_unit`` (without it the bootstrap leaves the data and diverges) the error fell
    to 1.6-3.2 return per metre, but the goals then held only under a 20x stronger meta prior
    (``experiments/studies/pickplace_critic_check.py``; docs/BENCHMARKS.md). Off by default."""

    critic_head: str = "mlp"
    """``mlp``: ``Q`` an MLP of ``(o, a)`` (``networks.Critic``); ``quadratic``: ``Q`` quadratic
    in the action with the coefficients an MLP of ``o`` (``networks.QuadraticCritic``, Gu et al.
    2016's normalized advantage function), a local model whose action gradient holds beyond the
    exploring actions it was fitted on."""

    network_dtype: str = "float32"
    """The dtype the actor's and critics' layers compute in: ``float32`` or ``bfloat16``
    (parameters, optimiser state and outputs stay float32; a throughput lever:
    docs/BENCHMARKS.md)."""

    ensemble: int = 0
    """> 0: this many critics, independently initialised and trained on the same batches; the
    actor ascends their mean (an ensemble's mean Q has a lower-variance action gradient than one
    critic's; cf. Chen et al. 2021, REDQ), the bootstrap takes the smaller of the first two
    (``twin_critics``) or the first. 0: the twin pair (or one critic), the first ascended."""

    @property
    def num_critics(self) -> int:
        if self.ensemble > 0:
            return self.ensemble
        return 2 if self.twin_critics else 1
