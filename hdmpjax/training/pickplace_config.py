"""The pick-and-place experiments' configuration (paper V-C, cases 1 and 2): the task, the
scene with the object where the case puts it, the learners' settings, and the generated
demonstration. The run is ``training.pickplace``, its evaluation ``training.pickplace_eval``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hdmpjax.demo import ur3_demos
from hdmpjax.envs.scene_config import SceneConfig, for_batch
from hdmpjax.rl.ddpg_config import DDPGConfig
from hdmpjax.rl.hierarchy_config import HierarchyConfig
from hdmpjax.tasks.pickplace import PickPlaceTask
from hdmpjax.tasks.ur3_plant import pose_reference
from hdmpjax.training.hrl_config import DMPConfig, HRLConfig, episodes_at_once
from hdmpjax.training.train import TrainConfig

CASES = {
    1: (tuple(ur3_demos.OBJECT_CASE1), float(ur3_demos.CASE1_YAW)),
    2: (tuple(ur3_demos.OBJECT_CASE2), float(ur3_demos.CASE2_YAW)),
}


@dataclasses.dataclass(frozen=True)
class PickPlaceConfig(HRLConfig):
    """``pickplace`` (case 1) and ``pickplace_case2``; the training budget is a GPU one."""

    case: int = 1
    """1: the horizontal/vertical demo; 2: the same with the object moved (paper V-C)."""
    physics: bool = True
    """Track the DMP with the UR3 in MJX. False: the DMP's output is the pose, the object counts
    as held (G = 0) and success is not measured (NaN); a fast CPU study of eq. 7's path and
    goal terms only, not a result."""
    env: SceneConfig = SceneConfig(object_pos=None, object_noise=0.005, max_contact_points=16)
    """The UR3 scene (``hdmpjax.envs.SceneConfig``): the object's start ``env.object_pos``
    (before its noise; the case's when None), whose uniform xy noise ``env.object_noise``
    (half-width 5 mm, in training and evaluation) and the MJX contact cap 16, which keeps the
    open-loop placement and the friction grasp (docs/PHYSICS.md) at 1.7x the uncapped step rate
    on the GPU. A user's demo (``--demo``) must grasp at ``env.object_pos``; the generated one
    is made for it."""
    eval_episodes: int = 32
    """Greedy evaluation episodes per seed after training (new PRNG keys)."""
    replay_check: bool = True
    """With ``physics=False``: play each seed's learned reference (its first evaluation episode)
    through the UR3's IK and servos in C MuJoCo with the cylinder at that episode's start, and
    report in ``summary.json`` (``replay``) whether it places the cylinder (~10 s per seed on a
    CPU). Without physics the learner cannot see the shelf or what the arm can track: at a
    study budget 5 of 8 learned paths hit the shelf (docs/BENCHMARKS.md)."""
    policy: str = "kept"
    """The policy a run reports as its result: ``kept``, per seed the actors with the best
    greedy return seen in training (``train.KeptPolicy``: the pre-trained policy is the floor, a
    conservative update), or ``final``, the last iterate. The summary reports beside it, on the
    same new episodes, the last iterate (``final_iterate``) or, with ``final``, the best
    checkpoint, and the pre-trained policy (``pretrained_eval``)."""
    pretrain_iters: int = 30_000
    """Adam steps of actor pre-training (with the two settings below)."""
    pretrain_lr: float = 3e-3
    pretrain_lr_end: float | None = 1e-6
    pretrain_standardized: bool = True
    """Pre-training's step size decays from 3e-3 to 1e-6 (cosine) and each output's error is in
    units of its target's std. The gripper's forcing targets are 6-13x the others' (RMS 65
    against 5-11): under the paper's raw squared error at its constant 1e-4 (30k steps) the
    pose outputs kept errors up to 2.3, the pre-trained reference was up to 2.1 cm off the demo,
    its greedy eq. 7 return -38.7 against -27.5 for the demo's exact fit (which the black-box
    baselines start from) and its path 1.332 m against 1.303 m (100k steps on an H100: 1.335 m);
    the decay alone: -33.6. With both: 1.7 mm, -28.8, 1.308 m, grasp and release within 0.4 mm
    (5 seeds, CPU; docs/BENCHMARKS.md, "pre-training to the demo's exact fit")."""
    task: PickPlaceTask = PickPlaceTask()
    dmp: DMPConfig = DMPConfig(formulation="rotated")
    """``rotated``: f turned and stretched with the option's displacement, so that goals moved
    towards the shortcut shorten the path (under ``unscaled`` every such move lengthened it;
    docs/BENCHMARKS.md, the landscape study)."""
    goal_margin: float = 0.05
    hierarchy: HierarchyConfig = HierarchyConfig(
        sub_noise=0.1,
        meta_noise=0.01,
        meta_dims=3,
        meta_monte_carlo=True,
        split_exploration=True,
        option_noise=(1.0, 3.0, 3.0, 1.0, 1.0),
        goal_axis_noise=(1.0, 1.0, 0.2),
        option_prior=(5.0, (0.005, 0.005, 5e-5), (0.005, 0.005, 0.005), 5.0, 1.0),
    )
    """The meta-controller picks goal positions (as the paper's V-C meta does); its critic learns
    from Monte-Carlo option returns of episodes that move one goal with the rest greedy (see
    ``HierarchyConfig``). With TD targets and both levels exploring at once its goal gradient
    was 100-1000x off eq. 7's pull (docs/BENCHMARKS.md). The via-points (options 2 and 3)
    explore 3 cm horizontally, the goals that eq. 7 ties to points 1 cm, and every goal's height
    a fifth of that. The grasp and release goals are held 5x harder than the others (meta
    prior 100: at 20 one seed's grasp goal drifted 7-10 mm off once the actors moved), the
    via-points' horizontal position 200x more loosely (0.1) and every height 100x harder
    (``meta.prior_axes``) except the lifted point's (0.1): a via-point below the release height
    inside the shelf's radius pays eq. 7's height term, which the critic misjudged, while the
    lifted point lies 44 cm from the release, outside it, and the black-box optimum of the same
    goals lowers it 4-7 cm. In a per-axis entry the dimensions past it (orientation, gripper:
    not picked, ``meta_dims=3``, but outputs of the same network) keep the base weight 20.
    Over 8 seeds (CPU, without physics, paired, the actors then moving from iteration 5;
    docs/BENCHMARKS.md, "the shortcut is in the goals") the kept policy gains +6.3 over the
    pre-trained return on average against +5.3 with every height held and the via-points' x-y at
    0.2, the last iterate +4.4 against +2.7, the mean path 1.287 m against 1.311 m; at this
    config's own budget (5 seeds) +7.9 against +6.0 and 1.271 m against 1.295 m, above the
    pre-trained return on every seed."""
    sub: DDPGConfig = DDPGConfig(prior_weight=10.0, normalize_q=True)
    """The sub-actor's proximal term 10 (2 before the pre-training above): from the accurate
    start the first sub-actor updates at 2 cost one seed of five 15 of return (the destination
    and release terms) that it never won back (kept: the pre-trained actors); at 10 every seed
    of 15 (3 sets of 5) gains 2.1-6.5 (CPU without physics; docs/BENCHMARKS.md)."""
    meta: DDPGConfig = DDPGConfig(
        actor_lr=3e-4,
        batch_size=64,
        prior_weight=20.0,
        prior_axes=(1.0, 1.0, 100.0),
        normalize_q=True,
        residual_critic=True,
        critic_head="quadratic",
    )
    """Both actors are held near their pre-trained outputs, with the Q term scaled by 1/mean|Q|
    (TD3+BC): a dropped object costs 50 per second of G(t) against returns of -36, and with the
    unscaled term one such exploring episode made the meta critic's Q jump and the grasp goal
    move 6-24 cm. The meta-critic sees the goal as its offset from the pre-trained one
    (``residual_critic``: standardised by the centimetre exploration, not by the goals' spread
    over the options), and prior 20 (100 for the grasp and release, 0.1 for the via-points'
    horizontal position: the factors of ``hierarchy.option_prior``; heights 100x:
    ``prior_axes``) holds the goals while the critic's gradient moves them (prior 5 on every
    goal: a larger first-update dip; CPU study in docs/BENCHMARKS.md). The meta-critic is
    quadratic in the goal offset (``critic_head="quadratic"``, a normalized advantage function:
    a local model of each option's return fitted on its goal-exploring episodes): with the MLP
    critic the goals moved ~1 mm of path per iteration; with this one the run at this budget (32
    meta updates per iteration) shortens the path to 1.22 m against 1.26 m (5 seeds, each above
    its pre-trained return, all placing the cylinder in the C MuJoCo replay), an 8-seed study of
    512 x 45 episodes to 1.17 m against 1.26 m, where 5 of 8 paths no longer place it (the arm
    or the cylinder hits the shelf: without physics the learner cannot see it; CPU without
    physics; docs/BENCHMARKS.md, "a quadratic meta-critic")."""
    train: TrainConfig = TrainConfig(
        num_envs=128,
        iterations=40,
        iterations_per_chunk=1,
        checkpoint_every=5,
        sub_updates=64,
        meta_updates=32,
        actor_delay=2,
        sub_buffer=700_000,
        meta_buffer=1_600,
        time_limit_s=510.0,
    )
    """128 episodes per iteration and seed (5 seeds: 640 in one batch), at most 40 iterations,
    within 510 s of pre-training + compile + training, so that the whole run with its
    evaluation ends within 10 minutes on one GPU. Measured with physics in the loop
    (docs/BENCHMARKS.md): ~12 s per iteration on an H100, where 510 s hold 31 iterations
    (path 1.221 m, 6.3 % shorter than the demo's, every seed above its pre-trained return,
    160/160 placed; whole run 539 s). The chunk compiles while the device pre-trains and the
    evaluation in a thread while it trains (``runner.train_chunks``); a chunk is one iteration,
    so the budget stops within one of its end (a checkpoint every 5). The meta buffer holds
    the last 5 iterations' option returns (64 meta episodes x 5 options each): Monte-Carlo
    returns of older greedy policies go stale. The actors move from iteration 2
    (the critics fitted on two iterations' data, the kept policy the floor): the goals move a
    few millimetres per iteration and a longer run keeps shortening the path (90 iterations:
    1.223 m, CPU), so each iteration counts; 2 instead of 5 gave +7.8 against +6.3 on 8 seeds
    and 1.256 m against 1.287 m (CPU without physics; docs/BENCHMARKS.md, "every iteration
    counts"). 32 meta updates per iteration: with
    the old pre-training 64 gained more (+11.2 against +9.2) and placed 14 of 15; from the
    accurate pre-training, 64 shortened the paths to 1.17 m and 3 of 5 hit the shelf in the C
    MuJoCo replay, 32 placed all 15 (case 1: kept return -24.0 / -23.5 on two sets of 5 seeds,
    paths 1.196 / 1.180 m; case 2: -24.4, 1.228 m; the old defaults -27.4 / -30.8 / -27.6; CPU
    without physics; docs/BENCHMARKS.md, "pre-training to the demo's exact fit")."""


def object_position(cfg: PickPlaceConfig) -> tuple[float, float, float]:
    """Where the object starts (before its noise): ``cfg.env.object_pos`` or the case's."""
    if cfg.case not in CASES:
        raise ValueError(f"unknown case {cfg.case}; choose from {sorted(CASES)}")
    pos = cfg.env.object_pos
    if pos is None:
        return CASES[cfg.case][0]
    if len(pos) != 3 or not np.all(np.isfinite(pos)):
        raise ValueError(f"env.object_pos must be 3 finite numbers [m], got {pos}")
    return tuple(float(v) for v in pos)


def demonstration(cfg: PickPlaceConfig) -> np.ndarray:
    """The generated (T + 1, 7) demonstration (x, y, z, q1, q2, q3, e) at 125 Hz of the case
    (with the object at ``object_position(cfg)``)."""
    obj = object_position(cfg)
    demo = ur3_demos.pick_and_place(obj, cfg.demo_seed, yaw=CASES[cfg.case][1])
    return np.asarray(pose_reference(demo.position, demo.orientation, demo.gripper), np.float64)


def evaluated_policies(cfg: PickPlaceConfig) -> int:
    """The policies the run's evaluation steps together (``pickplace_eval.evaluate_run``): the
    last iterate, the pre-trained policy and, for ``policy="kept"``, the kept policy and the
    last iterate's check."""
    return 4 if cfg.policy == "kept" else 2


def env_config(cfg: PickPlaceConfig) -> SceneConfig:
    """``cfg.env`` with the object where the case (or ``env.object_pos``) puts it, sized for
    the most episodes stepped at once: every seed's exploring episodes and greedy lane, or the
    evaluation's (MJX-Warp's shared contact buffer, ``for_batch``)."""
    evaluated = evaluated_policies(cfg) * cfg.seeds * cfg.eval_episodes
    episodes = max(episodes_at_once(cfg), evaluated)
    return for_batch(dataclasses.replace(cfg.env, object_pos=object_position(cfg)), episodes)
