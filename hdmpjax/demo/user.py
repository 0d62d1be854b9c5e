"""A user's demonstration file as an experiment's task: ``hdmpjax train EXP --demo FILE``.

``load_any`` reads any demo file (hdmpjax CSV / NPZ, or a UR RTDE recording); each experiment's
adapter (named in ``hdmpjax.registry``) checks it for that task and returns ``(cfg, demo)``: the
config with the task sized to the demo, and the demo in the form the runner takes. Everything
here runs before anything compiles; a problem is a ``DemoError`` naming the file and what is
wrong, and nothing is written.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from hdmpjax.demo.demonstration import DemoError, Demonstration
from hdmpjax.demo.files import load_demo

MAX_TCP_SPEED = 1.0
"""[m/s] The UR3's typical tool speed (Universal Robots, UR3 technical specifications): a demo
moving faster is one the arm cannot follow (or a file in the wrong units / time base)."""
REACH_TOL = 0.005
"""[m] Largest IK residual along the demo: the TCP pose must be one the UR3 can take."""
GRASP_TOL = 0.03
"""[m] Largest distance between the demo's TCP at the grasp and the object's grasp point."""
CLOSED = 0.5
"""Gripper signal (0 open, 1 closed) above which the gripper counts as closed."""


def load_any(path: str | Path, gripper_column: str | None = "gripper") -> Demonstration:
    """The demonstration in ``path``: a UR RTDE CSV (recognised by its ``actual_TCP_pose_0``
    column; ``gripper_column`` is its gripper signal, when it has one) or an hdmpjax CSV / NPZ."""
    from hdmpjax.demo.rtde import is_rtde_csv, load_rtde_csv

    path = Path(path)
    if not path.is_file():
        raise DemoError(f"{path}: no such file")
    if path.suffix == ".csv" and is_rtde_csv(path):
        with path.open("rb") as f:
            head = f.readline().decode("utf-8", "replace").strip().split(",")
        column = gripper_column if gripper_column in head else None
        return load_rtde_csv(path, column, rate_hz=None)
    return load_demo(path)


def check_followable(demo: Demonstration, source: str) -> None:
    """The TCP speed stays within ``MAX_TCP_SPEED``."""
    speed = np.linalg.norm(np.diff(demo.position, axis=0), axis=1) / np.diff(demo.time)
    if np.any(speed > MAX_TCP_SPEED):
        row = int(np.argmax(speed > MAX_TCP_SPEED)) + 1
        raise DemoError(
            f"{source}: the TCP moves at {speed[row - 1]:.2f} m/s at row {row}, faster than the "
            f"UR3 can follow ({MAX_TCP_SPEED} m/s); is the time column in seconds?"
        )


def check_in_reach(demo: Demonstration, source: str, every: int = 10) -> None:
    """Damped-least-squares IK (``robot.kinematics.ik``) reaches every ``every``-th pose (and
    the last) within ``REACH_TOL``, each solve started from the one before."""
    import jax

    from hdmpjax.envs.ur3_pickplace import UR3PickPlace
    from hdmpjax.robot import kinematics

    if demo.orientation is None:
        raise DemoError(f"{source}: the UR3 tasks need the tool orientation (qw..qz columns)")
    rows = np.unique(np.r_[np.arange(0, demo.num_samples, every), demo.num_samples - 1])
    pos = np.asarray(demo.position[rows], np.float32)
    quat = np.asarray(demo.orientation[rows], np.float32)

    def step(q, target):
        result = kinematics.ik(target[0], target[1], q, iterations=100)
        return result.q, result.pos_err

    _, errors = jax.jit(lambda q0: jax.lax.scan(step, q0, (pos, quat)))(UR3PickPlace().home_q)
    errors = np.asarray(errors)
    if np.any(errors > REACH_TOL):
        k = int(np.argmax(errors > REACH_TOL))
        raise DemoError(
            f"{source}: the pose at row {rows[k]} (TCP {np.round(pos[k], 3).tolist()} m) is out "
            f"of the UR3's reach: IK ends {1e3 * errors[k]:.1f} mm from it"
        )


def _on_task_clock(demo: Demonstration, dt: float, source: str, need: tuple[str, ...]):
    """The demo checked for the UR3 and resampled at the task's step ``dt``."""
    for name in need:
        if getattr(demo, name) is None:
            raise DemoError(f"{source}: this experiment needs the demo's {name}, the file has none")
    if demo.num_dims != 3:
        raise DemoError(f"{source}: the UR3 tasks need 3-D TCP positions, got {demo.num_dims}-D")
    check_followable(demo, source)
    out = demo.resample(1.0 / dt)
    check_in_reach(out, source)
    return out


def _scaled(ends: tuple[int, ...], num_steps: int) -> tuple[int, ...]:
    """Option ends at the same fractions of an episode of ``num_steps`` steps."""
    old = ends[-1]
    scaled = [max(1, round(e * num_steps / old)) for e in ends[:-1]]
    return (*sorted(set(scaled)), num_steps)


def position_demo(cfg, demo: Demonstration, source: str):
    """Via-point task: the demo's positions at the task's ``num_steps + 1`` samples."""
    task = cfg.task
    dims = len(task.via_points[0])
    if demo.num_dims != dims:
        raise DemoError(f"{source}: the via-points are {dims}-D, the demo is {demo.num_dims}-D")
    out = demo.resample(task.num_steps / demo.duration)
    if out.num_samples != task.num_steps + 1:  # rounding of the rate: interpolate exactly
        t = np.linspace(demo.time[0], demo.time[-1], task.num_steps + 1)
        return cfg, np.stack([np.interp(t, demo.time, p) for p in demo.position.T], axis=1)
    return cfg, np.asarray(out.position)


def reach_demo(cfg, demo: Demonstration, source: str):
    """UR3 reach (``improve``, ``generalize``): at the task's step, the task sized to the demo
    (its duration; option ends at the default's fractions)."""
    out = _on_task_clock(demo, cfg.task.dt, source, ("orientation",))
    n = out.num_samples - 1
    task = dataclasses.replace(
        cfg.task, num_steps=n, segment_ends=_scaled(cfg.task.segment_ends, n)
    )
    return dataclasses.replace(cfg, task=task), out


def pickplace_demo(cfg, demo: Demonstration, source: str):
    """Pick-and-place: grasp and release found from the gripper signal, the task sized to the
    demo, the grasp checked against the object's position (``cfg.env.object_pos``)."""
    from hdmpjax.demo import ur3_demos
    from hdmpjax.tasks.ur3_plant import pose_reference
    from hdmpjax.training.pickplace import object_position

    out = _on_task_clock(demo, cfg.task.dt, source, ("orientation", "gripper"))
    closed = out.gripper > CLOSED
    if not closed.any() or closed[0]:
        raise DemoError(
            f"{source}: the gripper signal must start open and close once (0 open, 1 closed; "
            f"max {out.gripper.max():.2f}, first {out.gripper[0]:.2f})"
        )
    close_at = int(np.argmax(closed))
    if closed[close_at:].all():
        raise DemoError(f"{source}: the gripper closes at row {close_at} and never opens again")
    open_at = close_at + int(np.argmax(~closed[close_at:]))
    # grasp: the gripper fully closed (its signal's maximum); release: the last step before it
    # starts to open (the signal's last maximum before open_at)
    held = out.gripper[close_at:open_at]
    full = np.flatnonzero(held >= held.max() - 1e-6)
    grasp, release = close_at + int(full[0]), close_at + int(full[-1])
    n = out.num_samples - 1
    if not 0 < grasp < release < n:
        raise DemoError(f"{source}: grasp (row {grasp}) and release (row {release}) overlap")
    obj = np.asarray(object_position(cfg))
    at = obj + np.array([0.0, 0.0, ur3_demos.GRASP_HEIGHT - ur3_demos.HALF_HEIGHT])
    miss = float(np.linalg.norm(out.position[grasp] - at))
    if miss > GRASP_TOL:
        raise DemoError(
            f"{source}: the demo grasps at {np.round(out.position[grasp], 3).tolist()} m, "
            f"{100 * miss:.1f} cm from the object's grasp point {np.round(at, 3).tolist()} m; "
            f"put the object there with --set env.object_pos=[x,y,z] (its centre: z is half its "
            f"height, {ur3_demos.HALF_HEIGHT})"
        )
    lift, shelf = (grasp + round(f * (release - grasp)) for f in (150 / 675, 475 / 675))
    task = dataclasses.replace(
        cfg.task, num_steps=n, grasp_step=grasp, release_step=release,
        segment_ends=(grasp, lift, shelf, release, n),
    )  # fmt: skip
    array = pose_reference(out.position, out.orientation, out.gripper)
    return dataclasses.replace(cfg, task=task), np.asarray(array, np.float64)
