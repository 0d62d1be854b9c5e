"""Seeded UR3 demonstrations at 125 Hz (paper §V): 7 variables = TCP position (3), orientation (4,
wxyz), gripper e.

Every segment is a minimum-jerk move (Flash & Hogan 1985), :math:`s(u) = 10u^3 - 15u^4 + 6u^5`,
position interpolated linearly in s, orientation by slerp in s, gripper e (0 open, 1 closed)
likewise. Scene numbers are those of mjcf/pickplace.xml (docs/PHYSICS.md): the tool stays
horizontal with tool y = world +z (the cylinder's axis), its approach axis tool z is yawed by
``CASE1_YAW`` / ``CASE2_YAW`` at the object and by 0 (+x) at the shelf.

Run ``python -m hdmpjax.demo.ur3_demos [out_dir]`` to write the NPZ files (keys time, position,
orientation, gripper) to experiments/demos/.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from hdmpjax.demo.demonstration import Demonstration, from_arrays
from hdmpjax.demo.files import save_demo

RATE_HZ = 125.0
HOME_Q = np.array([-0.388110298, -1.286136031, 1.776315934, -0.490179904, 2.753482356, 0.0])
"""Keyframe "home" of mjcf/pickplace.xml; its TCP is HOME_TCP with yaw HOME_YAW."""
HOME_TCP = np.array([0.28, -0.16, 0.20])
HOME_YAW = np.deg2rad(-90.0)
CASE1_YAW = np.deg2rad(-90.0)
CASE2_YAW = np.deg2rad(-65.0)
"""Approach yaws at the object: clear of the shelf and of wrist / shoulder singularities
(docs/PHYSICS.md)."""
GRASP_HEIGHT = 0.06
"""TCP height above the object's bottom at the grasp."""
HALF_HEIGHT = 0.04
"""Half the cylinder's height [m] (mjcf/pickplace.xml): its centre above its bottom."""
PRE_GRASP_BACK = 0.08
PLACE_TCP = np.array([0.34, 0.24, 0.23])
"""TCP at release: the held cylinder's bottom about 1.5 cm above the board (z 0.15) once the grip
has settled; released, it drops onto the board and stands. (At 0.215 the clearance was about 1 mm
and a pre-trained DMP 2 mm low caught the board's front edge and tipped the cylinder: measured in
C MuJoCo.)"""
PRE_PLACE_TCP = np.array([0.14, 0.24, 0.23])
PLACE_TARGET = np.array([0.34, 0.24, 0.19])
"""Object centre when standing on the board (board top 0.15 + half height 0.04)."""
OBJECT_CASE1 = np.array([0.30, -0.20, 0.04])
OBJECT_CASE2 = np.array([0.30, -0.12, 0.04])
REACH_TARGET = np.array([0.22, -0.30, 0.22])
"""V-B initial reach target; GENERALIZATION_TARGETS are the P1..P4 around it. Played open loop in
C MuJoCo, the straight reach, the detour and P1..P4 track within 0.4 mm; the earlier target
(0.30, -0.05, 0.25) drove wrist 1 into the shelf's right wall and top (6.5 cm short)."""
GENERALIZATION_TARGETS = REACH_TARGET + np.array(
    [[0.05, 0.05, 0.0], [0.05, -0.05, 0.0], [-0.05, 0.05, 0.0], [-0.05, -0.05, 0.0]]
)


def min_jerk(u: np.ndarray) -> np.ndarray:
    """s(u) = 10u³ - 15u⁴ + 6u⁵ on u in [0, 1]: zero velocity and acceleration at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def tool_quat(yaw: float) -> np.ndarray:
    """Quaternion (wxyz) of the horizontal tool: tool z = (cos ψ, sin ψ, 0), tool y = +z, tool x =
    y × z; the base orientation (tool z = +x, tool x = +y, tool y = +z) yawed by ψ about world z.
    """
    base = Rotation.from_quat([0.5, 0.5, 0.5, 0.5], scalar_first=True)
    return (Rotation.from_euler("z", yaw) * base).as_quat(scalar_first=True)


def _slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Slerp (``scipy.spatial.transform.Slerp``, shortest arc) from unit quaternion q0 to q1 (wxyz)
    at fractions s in [0, 1]; the results keep q0's sign."""
    ends = Rotation.from_quat(np.stack([q0, q1]), scalar_first=True)
    return Slerp([0.0, 1.0], ends)(s).as_quat(scalar_first=True)


def _compose(
    start: tuple[np.ndarray, float, float],
    segments: Sequence[tuple[float, np.ndarray, float, float]],
    rng: np.random.Generator,
    time_jitter: float,
) -> Demonstration:
    """Chains min-jerk segments (duration, position, yaw, gripper) from ``start`` = (position,
    yaw, gripper).

    Each duration is scaled by a factor drawn uniformly from [1 - time_jitter, 1 + time_jitter].
    """
    pos, yaw, grip = np.asarray(start[0], float), start[1], start[2]
    P, Q, G = [pos[None]], [tool_quat(yaw)[None]], [np.array([grip])]
    for duration, p1, yaw1, g1 in segments:
        n = max(int(round(duration * rng.uniform(1 - time_jitter, 1 + time_jitter) * RATE_HZ)), 1)
        s = min_jerk(np.arange(1, n + 1) / n)
        P.append(pos + s[:, None] * (np.asarray(p1) - pos))
        Q.append(_slerp(tool_quat(yaw), tool_quat(yaw1), s))
        G.append(grip + s * (g1 - grip))
        pos, yaw, grip = np.asarray(p1, float), yaw1, g1
    position = np.concatenate(P)
    time = np.arange(len(position)) / RATE_HZ
    return from_arrays(time, position, np.concatenate(Q), np.clip(np.concatenate(G), 0.0, 1.0))


def pick_and_place(
    object_pos: Sequence[float] = tuple(OBJECT_CASE1),
    seed: int = 0,
    time_jitter: float = 0.0,
    yaw: float = CASE1_YAW,
    home: Sequence[float] = tuple(HOME_TCP),
) -> Demonstration:
    """Paper V-C demo from horizontal and vertical moves only.

    home → over pre-grasp (horizontal) → down (vertical) → approach (horizontal) → close → lift
    (vertical) → transfer (horizontal, yaw turns to 0) → insert into the shelf along +x
    (horizontal) → open → retreat (−x).
    """
    rng = np.random.default_rng(seed)
    obj = np.asarray(object_pos, float)
    z_tool = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    grasp = obj + np.array([0.0, 0.0, GRASP_HEIGHT - HALF_HEIGHT])
    pre = grasp - PRE_GRASP_BACK * z_tool
    lift = np.array([grasp[0], grasp[1], PLACE_TCP[2]])
    home = np.asarray(home, float)
    above = np.array([pre[0], pre[1], home[2]])
    yp = yaw
    segments = [
        (0.8, above, yp, 0.0),
        (1.2, pre, yp, 0.0),
        (1.0, grasp, yp, 0.0),
        (0.6, grasp, yp, 1.0),  # close
        (1.2, lift, yp, 1.0),
        (2.6, PRE_PLACE_TCP, 0.0, 1.0),
        (1.6, PLACE_TCP, 0.0, 1.0),
        (0.6, PLACE_TCP, 0.0, 0.0),  # open
        (1.2, PRE_PLACE_TCP, 0.0, 0.0),
    ]
    return _compose((home, HOME_YAW, 0.0), segments, rng, time_jitter)


def detour_reach(seed: int = 0, time_jitter: float = 0.0) -> Demonstration:
    """Paper V-A: a poor demonstration that detours from HOME_TCP to REACH_TARGET (up, sideways,
    back down)."""
    rng = np.random.default_rng(seed)
    yp = HOME_YAW
    via1 = HOME_TCP + np.array([-0.04, 0.0, 0.12])
    via2 = REACH_TARGET + np.array([-0.06, -0.06, 0.08])
    segments = [(1.0, via1, yp, 0.0), (1.2, via2, yp, 0.0), (1.0, REACH_TARGET, yp, 0.0)]
    return _compose((HOME_TCP, yp, 0.0), segments, rng, time_jitter)


def initial_reach(seed: int = 0, time_jitter: float = 0.0) -> Demonstration:
    """Paper V-B: a straight min-jerk reach from HOME_TCP to REACH_TARGET (P1..P4 =
    GENERALIZATION_TARGETS)."""
    rng = np.random.default_rng(seed)
    return _compose(
        (HOME_TCP, HOME_YAW, 0.0), [(2.0, REACH_TARGET, HOME_YAW, 0.0)], rng, time_jitter
    )


def all_demos(seed: int = 0) -> dict[str, Demonstration]:
    """The four demos by file stem."""
    return {
        "ur3_pickplace_case1": pick_and_place(OBJECT_CASE1, seed),
        "ur3_pickplace_case2": pick_and_place(OBJECT_CASE2, seed, yaw=CASE2_YAW),
        "ur3_detour_reach": detour_reach(seed),
        "ur3_initial_reach": initial_reach(seed),
    }


def write_demos(out_dir: str | Path = "experiments/demos", seed: int = 0) -> list[Path]:
    """Saves all_demos(seed) as NPZ (keys time, position, orientation, gripper); returns the
    paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, demo in all_demos(seed).items():
        save_demo(demo, out / f"{name}.npz")
        paths.append(out / f"{name}.npz")
    return paths


if __name__ == "__main__":
    for p in write_demos(*sys.argv[1:2]):
        print(p)
