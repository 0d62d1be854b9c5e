"""The pick-and-place scene's MuJoCo model: where its MJCF is (``scene_path``), the model with
MJX's collision limits and the solver's settings of a ``SceneConfig`` (``load_model``,
``scene_model``, which also refuses what no scene can have), and MJX-Warp's warning filter."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import mujoco

from hdmpjax.envs._mjx import mjx
from hdmpjax.envs.scene_config import IMPLS, SceneConfig, warp_installed


def scene_path(name: str = "pickplace.xml") -> Path:
    """An MJCF file of the scene: from the installed package ``hdmpjax.mjcf`` (the repository's
    ``mjcf/``), or from ``mjcf/`` beside the package when run from a source tree uninstalled."""
    try:
        path = Path(str(resources.files("hdmpjax.mjcf") / name))
    except ModuleNotFoundError:
        path = None
    if path is None or not path.exists():
        path = Path(__file__).resolve().parents[2] / "mjcf" / name
    return path


MJCF_PATH = scene_path()


def load_model(
    xml_path: str,
    max_contact_points: int = -1,
    max_geom_pairs: int = -1,
    solver_iterations: int = 0,
    ls_iterations: int = 0,
    timestep: float = 0.0,
) -> mujoco.MjModel:
    """The scene's MjModel with MJX's collision limits and the solver's iteration counts set.

    ``max_contact_points`` / ``max_geom_pairs`` >= 1 become the MJX custom numerics of those
    names (one in the file is replaced; -1: none): the contact cap keeps the deepest contacts
    per condim group after narrow phase, the pair cap keeps, per pair of geom types, the pairs
    nearest by bounding sphere before it (MJX ``collision_driver``; planes are never culled).
    ``solver_iterations`` / ``ls_iterations`` >= 1 override ``<option iterations / ls_iterations>``
    (0: the file's); ``timestep`` > 0 overrides ``<option timestep>``."""
    limits = {"max_contact_points": max_contact_points, "max_geom_pairs": max_geom_pairs}
    for name, value in limits.items():
        if value != -1 and value < 1:
            raise ValueError(f"{name} must be -1 (no cap) or >= 1: {value}")
    for name, value in (("solver_iterations", solver_iterations), ("ls_iterations", ls_iterations)):
        if value < 0:
            raise ValueError(f"{name} must be 0 (the file's) or >= 1: {value}")
    if timestep < 0:
        raise ValueError(f"timestep must be 0 (the file's) or > 0: {timestep}")
    spec = mujoco.MjSpec.from_file(xml_path)
    for numeric in list(spec.numerics):
        if numeric.name in limits and limits[numeric.name] != -1:
            spec.delete(numeric)
    for name, value in limits.items():
        if value != -1:
            spec.add_numeric(name=name, data=[float(value)])
    if solver_iterations:
        spec.option.iterations = solver_iterations
    if ls_iterations:
        spec.option.ls_iterations = ls_iterations
    if timestep:
        spec.option.timestep = timestep
    return spec.compile()


def quiet_iteration_limit(model: mjx.Model) -> mjx.Model:
    """MJX-Warp prints a warning each step whose solver stops at ``<option iterations>`` or
    whose line search stops at ``ls_iterations``; the MJCF's 5 and 8 are chosen bounds (MJX-JAX
    and C MuJoCo stop there silently), so those two are dropped. Buffer overflows (contacts,
    constraint rows) still warn."""
    from mujoco.mjx.third_party.mujoco_warp import OverflowType

    opt = model.opt
    limits = OverflowType.ITERATIONS | OverflowType.LS_ITERATIONS
    warn = int(opt._impl.warn_overflow) & ~int(limits)
    return model.replace(opt=opt.replace(_impl=opt._impl.replace(warn_overflow=warn)))


def scene_model(c: SceneConfig) -> mujoco.MjModel:
    """The MjModel of ``c`` (``load_model``), or a ``ValueError`` naming the ``env`` key that no
    scene can have: a backend there is not (or MJX-Warp without warp-lang), MJX-Warp buffers
    < 1, a control period that is not a whole number of physics steps. Cheap (no MJX model):
    the trainers' config checks call it before a run directory exists."""
    m = load_model(
        c.xml_path or str(MJCF_PATH),
        max_contact_points=c.max_contact_points,
        max_geom_pairs=c.max_geom_pairs,
        solver_iterations=c.solver_iterations,
        ls_iterations=c.ls_iterations,
        timestep=c.timestep,
    )
    if c.impl not in IMPLS:
        raise ValueError(f"env.impl must be one of {IMPLS}, got {c.impl!r}")
    if c.impl == "warp" and min(c.warp_nconmax, c.warp_njmax, c.warp_worlds) < 1:
        raise ValueError(
            "env.warp_nconmax / env.warp_njmax / env.warp_worlds must be >= 1: "
            f"{c.warp_nconmax} / {c.warp_njmax} / {c.warp_worlds}"
        )
    if c.impl == "warp" and not warp_installed():
        raise ValueError(
            "env.impl=warp needs MuJoCo Warp's warp-lang, which is not installed: "
            "pip install -e '.[warp]' (a new run may step MJX-JAX instead: --set env.impl=jax)"
        )
    n_substeps = round(c.ctrl_dt / m.opt.timestep)
    if n_substeps < 1 or abs(n_substeps * m.opt.timestep - c.ctrl_dt) > 1e-9:
        raise ValueError(
            f"env.ctrl_dt {c.ctrl_dt} is not a multiple of the physics time step"
            f" {m.opt.timestep} (env.timestep, or the MJCF's when it is 0)"
        )
    return m
