"""Evaluation of pick-and-place policies on new episodes, paired: the last iterate, the kept
policy (``train.KeptPolicy``, with the last iterate checked by ``check_last``), the pre-trained
policy and the best checkpoint, each on the same evaluation episodes.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hdmpjax.envs.ur3_pickplace import object_start
from hdmpjax.training import checkpoint
from hdmpjax.training.pickplace_config import PickPlaceConfig, env_config, evaluated_policies
from hdmpjax.training.train import keep_better, kept_states, with_actors


def episode_keys(cfg: PickPlaceConfig, seed: int):
    """``cfg.eval_episodes`` episode keys per seed, drawn from ``seed``: shape (seeds, n, 2)."""
    n = cfg.eval_episodes
    return jax.random.split(jax.random.PRNGKey(seed), cfg.seeds * n).reshape(cfg.seeds, n, -1)


def evaluate_policy(cfg: PickPlaceConfig, evaluate, metrics_fn, states, seed: int):
    """The greedy policy of every seed on ``cfg.eval_episodes`` new episodes (object start noise
    drawn from ``seed``): ``report_of`` its episodes."""
    keys = episode_keys(cfg, seed)
    return report_of(cfg, metrics_fn, evaluate(states, keys), keys)


def evaluate_together(evaluate, runs):
    """``[evaluate(states, keys) for states, keys in runs]`` in one program (``evaluate`` a
    ``builder.GreedyEvaluation`` or ``evaluation_program``'s): the policies are stacked on a
    leading axis and their episodes step together."""
    stack = lambda *leaves: jnp.stack(leaves)  # noqa: E731
    lean = [_lean(states) for states, _ in runs]
    episodes = evaluate(jax.tree_util.tree_map(stack, *lean), stack(*(k for _, k in runs)))
    return [jax.tree_util.tree_map(lambda leaf, i=i: leaf[i], episodes) for i in range(len(runs))]


def evaluation_program(cfg: PickPlaceConfig, evaluate, like):
    """``evaluate_run``'s program compiled ahead of time for states shaped like ``like`` (the
    trained states' shapes and dtypes), while the device trains (``runner.train_chunks``'s
    ``beside``), so that the evaluation after training runs without a compile."""
    grow = lambda x: jax.ShapeDtypeStruct((evaluated_policies(cfg), *x.shape), x.dtype)  # noqa: E731
    states = jax.tree_util.tree_map(grow, _lean(like))
    keys = grow(jax.eval_shape(lambda: episode_keys(cfg, 0)))
    return evaluate.stacked.lower(states, keys).compile()


def _lean(states):
    """The greedy episode reads only the agent: the replay buffers stay out of stacked copies."""
    return states.replace(sub_buffer=None, meta_buffer=None)


def report_of(cfg: PickPlaceConfig, metrics_fn, episodes, keys):
    """Success rate, path length, tracking error and reward terms of greedy ``episodes`` (shape
    (seeds, n), run from ``keys``); and of each seed's first episode the measured and the
    reference 7-D paths and the object's start."""
    # HierarchicalAgent.start resets the plant with the second half of the episode key; the
    # starts come without a model (an eager vmap(env.reset) ran MJX forward op by op: minutes)
    plant_keys = jax.vmap(lambda k: jax.random.split(k)[1])(keys[:, 0])
    starts = jax.vmap(lambda k: object_start(env_config(cfg), k))(plant_keys)
    first = {
        "learned": np.asarray(jax.device_get(episodes.positions[:, 0])),
        "learned_reference": np.asarray(jax.device_get(episodes.references[:, 0])),
        "learned_object_start": np.asarray(jax.device_get(starts)),
    }
    outcome = jax.device_get(jax.vmap(jax.vmap(metrics_fn))(episodes))
    gap = episodes.positions[..., :3] - episodes.references[..., :3]
    tracking = np.linalg.norm(np.asarray(jax.device_get(gap)), axis=-1)
    terms = jax.device_get(episodes.reward_terms)
    returns = np.sum(np.asarray(jax.device_get(episodes.extrinsic)), -1)
    success = np.asarray(outcome["success"])
    report = {
        "success_rate": float(success.mean()),
        "success_rate_per_seed": success.mean(axis=1).tolist(),
        "eval_episodes": int(success.size),
        "learned_path_length_m": float(np.mean(outcome["path_length"])),
        "learned_path_length_per_seed_m": np.mean(outcome["path_length"], axis=1).tolist(),
        "grasp_dist_m": float(np.mean(outcome["grasp_dist"])),
        "release_dist_m": float(np.mean(outcome["release_dist"])),
        "tracking_error_mean_m": float(tracking.mean()),
        "tracking_error_max_m": float(tracking.max()),
        "reward_terms": {k: float(np.mean(v)) for k, v in terms.items()},
        "return": float(np.mean(returns)),
        "return_per_seed": np.mean(returns, axis=1).tolist(),
        "return_m": float(np.mean(outcome["return_m"])),
        "return_m_per_seed": np.mean(outcome["return_m"], axis=1).tolist(),
        "nonfinite_episodes": int(np.sum(outcome["nonfinite"])),
    }
    return report, first


def evaluate_run(cfg: PickPlaceConfig, evaluate, metrics_fn, states, seed: int, moved: bool):
    """The trained run's paired evaluation in one program (``evaluate_together``): the last
    iterate and the pre-trained policy on ``seed``'s episodes and, for ``policy="kept"``, the
    kept policy on them after ``check_last``'s check of the last iterate (on keys of its own).
    ``moved``: whether the actors were ever updated (if not, every policy is the pre-trained
    one and the last iterate is not checked). Returns ``(final, before, kept)``, each a
    ``report_of`` pair, and ``states`` with the checked kept policy."""
    keys = episode_keys(cfg, seed)
    runs = [(states, keys), (pretrained_states(states), keys)]
    if cfg.policy == "kept":
        runs += [(kept_states(states), keys), (states, check_keys(cfg))]
    episodes = evaluate_together(evaluate, runs)
    final, before = (report_of(cfg, metrics_fn, e, keys) for e in episodes[:2])
    if cfg.policy != "kept":
        return final, before, final, states
    if moved:
        states = with_last_checked(states, episodes[3])
    last = states.kept.iteration == states.iteration  # the seeds whose kept policy is the last
    pick = lambda new, old: jnp.where(last.reshape(-1, *[1] * (new.ndim - 1)), new, old)  # noqa: E731
    kept = jax.tree_util.tree_map(pick, episodes[0], episodes[2])
    return final, before, report_of(cfg, metrics_fn, kept, keys), states


def check_keys(cfg: PickPlaceConfig):
    """The keys of ``check_last``'s episodes, apart from every evaluation's."""
    return episode_keys(cfg, cfg.seed + 30_000)


def with_last_checked(states, episodes):
    """``states`` whose kept policy has the last actors as one more candidate, kept per seed
    where their mean greedy return over ``episodes`` (theirs, shape (seeds, n)) beats the kept
    one's (``train.keep_better``)."""
    returns = jnp.mean(jnp.sum(episodes.extrinsic, axis=-1), axis=-1)
    kept = jax.vmap(keep_better)(states.kept, states.agent, returns, states.iteration)
    return states.replace(kept=kept)


def check_last(cfg: PickPlaceConfig, evaluate, states):
    """``states`` whose kept policy has the last actors as one more candidate. Training checks
    an iterate's greedy return in the next iteration's batch, so the last one is unchecked; here
    it is measured on ``eval_episodes`` greedy episodes per seed of their own (keys apart from the
    evaluation's) and kept per seed where its mean return beats the kept one. Deterministic in
    ``states``: ``hdmpjax eval`` repeats the choice on the restored checkpoint."""
    return with_last_checked(states, evaluate(states, check_keys(cfg)))


def pretrained_states(states):
    """``states`` with both actors set back to their pre-trained parameters (``prior_actor``):
    the pre-trained policy, evaluated on the same episodes as the trained one (paired)."""
    return with_actors(states, states.agent.sub.prior_actor, states.agent.meta.prior_actor)


def evaluate_best(
    cfg: PickPlaceConfig, out: Path, evaluate, metrics_fn, like, final=None, done: int = -1
) -> dict:
    """The best ``hrl`` checkpoint (best greedy return seen in training) on the same evaluation
    episodes as the final parameters: the final ones come one actor update after any greedy
    check, so a run can hold the task in every logged iteration and still lose it at the end.
    When the best checkpoint is the final one (its step is ``done``), ``final``'s report is
    reused: the same parameters on the same episodes."""
    directory = out / "checkpoints" / "hrl"
    step = checkpoint.best_step(directory)
    if step is None:
        return {}
    if step == done and final is not None:
        report = final
    else:
        states = checkpoint.restore(directory, like, step)
        report, _ = evaluate_policy(cfg, evaluate, metrics_fn, states, cfg.seed + 10_000)
    return {"iteration": step, **summary_keys(report)}


def replay_learned(cfg: PickPlaceConfig, first: dict) -> dict:
    """``physics=False`` runs: each seed's learned reference (``first["learned_reference"]``,
    the DMP's output of its first evaluation episode) played through the UR3's IK and servos in
    C MuJoCo from that episode's object start (``ur3_cplayback.place_reference``): placed,
    distance to the target, tracked path and tracking error, per seed."""
    from hdmpjax.envs.ur3_cplayback import place_reference  # C MuJoCo: host side only
    from hdmpjax.envs.ur3_pickplace import UR3PickPlace

    env = UR3PickPlace(env_config(cfg))
    references, starts = first["learned_reference"], first["learned_object_start"]
    pairs = zip(np.asarray(references), np.asarray(starts), strict=True)
    rows = [place_reference(env, reference, start) for reference, start in pairs]
    per_seed = {key: [row[key] for row in rows] for key in rows[0]}
    return {"placed": int(sum(per_seed["placed"])), "seeds": len(rows),
            **{f"{key}_per_seed": values for key, values in per_seed.items()}}  # fmt: skip


def summary_keys(report: dict) -> dict:
    """The headline entries of an ``evaluate_policy`` report (for the policies beside the
    result)."""
    keys = ("success_rate", "success_rate_per_seed", "learned_path_length_m",
            "learned_path_length_per_seed_m", "grasp_dist_m", "release_dist_m", "return",
            "return_per_seed", "return_m")  # fmt: skip
    return {k: report[k] for k in keys}
