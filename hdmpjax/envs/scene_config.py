"""The UR3 pick-and-place scene's configuration (``SceneConfig``: control rate, IK, object and
target, success tolerances, the MJX backend and its contact / solver settings), nested by the
experiments as ``env``. The environment itself: ``envs.ur3_pickplace``."""

from __future__ import annotations

import dataclasses
import importlib.util

IMPLS = ("auto", "jax", "warp")


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """The UR3 pick-and-place scene and its controller (frozen; experiments nest it as ``env``
    and ``--set env.<key>=...`` changes it)."""

    ctrl_dt: float = 0.008
    """Control period [s]: 125 Hz as in the paper."""
    ik_iterations: int = 4
    """DLS iterations per control step (warm-started); docs/PHYSICS.md has the error vs
    iterations."""
    ik_damping: float = 1e-2
    velocity_feedforward: bool = True
    object_pos: tuple[float, float, float] | None = (0.30, -0.20, 0.04)
    """Object centre at reset (case 1; case 2 uses (0.30, -0.12, 0.04)). An experiment's config
    may leave it None for its own default (the pick-and-place case's); the env needs a value."""
    object_noise: float = 0.0
    """Half-width [m] of the uniform xy noise added to object_pos at reset."""
    place_target: tuple[float, float, float] = (0.34, 0.24, 0.19)
    place_tol: float = 0.02
    """Object centre within this distance [m] of place_target (and upright) counts as placed."""
    upright_cos: float = 0.985
    """cos(tilt) above which the object counts as upright (≈ 10°)."""
    impl: str = "auto"
    """MJX backend: ``"jax"`` (XLA, any device), ``"warp"`` (MuJoCo Warp through MJX: CUDA
    GPUs, or the CPU through Warp's own clang; needs ``pip install -e ".[warp]"``; float32, its
    contact and constraint buffers fixed by ``warp_nconmax`` / ``warp_njmax``;
    docs/PHYSICS.md) or ``"auto"``: ``"warp"`` on a GPU where warp-lang is installed, else
    ``"jax"`` (``auto_impl``; resolved once, before a run writes its config.json)."""
    warp_nconmax: int = 32
    """MJX-Warp only: contact slots per episode."""
    warp_worlds: int = 1
    """MJX-Warp only: the most episodes stepped in one batch (every ``vmap`` around
    ``env.step`` multiplied). MuJoCo Warp keeps one contact buffer for the whole batch, of
    ``naconmax = warp_nconmax * warp_worlds`` slots; a larger batch drops contacts (MuJoCo
    Warp prints an overflow warning). The trainers set it from their batch (``for_batch``)."""
    warp_njmax: int = 160
    """MJX-Warp only: constraint rows per episode (9 equality rows + 4 per pyramidal contact)."""
    xml_path: str = ""
    """The scene's MJCF file; '': the packaged ``mjcf/pickplace.xml`` (``scene_path``)."""
    max_contact_points: int = -1
    """MJX only: keep the ``max_contact_points`` deepest contacts per condim group each step
    (the MJX ``<custom><numeric name="max_contact_points">``); -1 keeps every contact slot
    (158 here, 641 constraint rows). C MuJoCo ignores it. docs/PHYSICS.md has the measured
    effect."""
    max_geom_pairs: int = -1
    """MJX only: per pair of geom types keep the ``max_geom_pairs`` pairs nearest by bounding
    sphere before narrow phase (MJX's broad-phase cull; -1: all 52 pairs). C MuJoCo ignores it."""
    solver_iterations: int = 0
    """Constraint solver iterations (0: the MJCF's 5)."""
    ls_iterations: int = 0
    """Line-search iterations (0: the MJCF's 8)."""
    timestep: float = 0.0
    """Physics time step [s] (0: the MJCF's 2 ms); ``ctrl_dt`` must be a multiple of it, the
    quotient being the physics sub-steps per control step."""


def default_config() -> SceneConfig:
    """A fresh default configuration."""
    return SceneConfig()


def warp_installed() -> bool:
    """Whether MuJoCo Warp can run: ``mujoco.mjx`` bundles ``mujoco_warp``, which needs the
    ``warp`` package (warp-lang, the ``warp`` extra). Looked up, not imported."""
    return importlib.util.find_spec("warp") is not None


def auto_impl(backend: str, warp_available: bool) -> str:
    """The backend that ``impl="auto"`` runs on JAX's default ``backend`` (``"cpu"``,
    ``"gpu"``, ...): MJX-Warp on a GPU that has it (one H100, case 1 of the defaults: 40
    training iterations in 215 s against MJX-JAX's 31 in 422 s, the same 160/160 placements),
    MJX-JAX everywhere else (on the CPU Warp's kernels are the slower: a tiny run 643 s against
    490 s). docs/BENCHMARKS.md has both."""
    return "warp" if backend == "gpu" and warp_available else "jax"


def resolve_impl(config: SceneConfig) -> SceneConfig:
    """``config`` with ``impl="auto"`` replaced by the backend it runs on here (``auto_impl``
    of ``jax.default_backend()``); any other ``impl`` unchanged."""
    if config.impl != "auto":
        return config
    import jax

    return dataclasses.replace(config, impl=auto_impl(jax.default_backend(), warp_installed()))


def resolve_scenes(cfg):
    """``cfg`` (an experiment's config, its scene at ``cfg.env``; or a ``SceneConfig``) with the
    scene's ``impl`` resolved (``resolve_impl``); a config without a scene as it is."""
    if isinstance(cfg, SceneConfig):
        return resolve_impl(cfg)
    env = getattr(cfg, "env", None)
    if not isinstance(env, SceneConfig) or env.impl != "auto":
        return cfg
    return dataclasses.replace(cfg, env=resolve_impl(env))


def for_batch(config: SceneConfig, episodes: int) -> SceneConfig:
    """``config`` (``impl`` resolved) with MJX-Warp's shared contact buffer sized for
    ``episodes`` stepped at once (never smaller than ``config.warp_worlds``); unchanged for
    MJX-JAX, whose buffers are per episode."""
    config = resolve_impl(config)
    if config.impl != "warp" or episodes <= config.warp_worlds:
        return config
    return dataclasses.replace(config, warp_worlds=int(episodes))
