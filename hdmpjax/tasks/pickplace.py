"""The pick-and-place task of paper sec. V-C (Figs. 8-11), reward eq. 7 term by term.

    R = -[ 10 (C1 + C2) + int_0^T ( D(t) + 50 G(t) + 1e-2 |xd|^2 ) dt ] - 10 |x(T) - x_dest|

    C1 = delta(t - t_grasp) |x - x_grasp|,   C2 = delta(t - t_release) |x - x_release|
    D(t) = w_orient |q(t) - q_demo(t)|  +  w_height [near the shelf, transporting] |z - z_release|
    G(t) = [transporting] (1 - grasped(t))

``x`` is the TCP position and ``q`` its orientation vector that MJX measures; ``grasped`` is the
environment's finger-contact test (gripper closed, fingers stopped short by the object, object
at the TCP). The paper gives D(t) in words: orientation "different from the demonstration" and
"the same height as the releasing point before arriving"; the weights and the shelf radius here
are ours. Eq. 7 has no destination term; as for the via-points (eq. 6), eq. 5's terminal term is
added so that the meta-controller cannot move the destination at will.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jax import Array


class PickPlacePoints(NamedTuple):
    """Where the episode must pass, cut from the demonstration."""

    grasp: Array  # (3,) TCP at the grasp (end of option 1)
    release: Array  # (3,) TCP at the release (end of option 2)
    destination: Array  # (3,) TCP at the end
    orientation: Array  # (T + 1, 3) the demo's orientation vector per step
    path_length: Array  # () the demo's TCP path length [m]


@dataclasses.dataclass(frozen=True)
class PickPlaceTask:
    """Timing and weights of eq. 7; the steps are those of ``ur3_demos.pick_and_place``."""

    num_steps: int = 1350
    dt: float = 0.008
    segment_ends: tuple[int, ...] = (450, 600, 925, 1125, 1350)
    """Option ends: grasped (gripper closed), lifted, before the shelf, at the release point,
    retreated: the demo's grasp, two via-points, release and destination. (With three options,
    grasp-release-destination, the 3x32 sub-actor's fit of the 675-step transport option was
    4 cm off; five options fit within 6 mm.)"""
    grasp_step: int = 450
    release_step: int = 1125
    point_weight: float = 10.0
    orient_weight: float = 1.0
    height_weight: float = 10.0
    shelf_radius: float = 0.2
    """Horizontal distance [m] from the release point inside which the height term applies."""
    hold_weight: float = 50.0
    speed_weight: float = 1e-2
    goal_weight: float = 10.0
    length_unit: float = 0.01
    """The unit [m] in which eq. 7 measures lengths (positions, distances, heights, and the
    velocities of the speed term in unit/s); orientation is in radians, time in seconds. The
    paper gives the weights without units. In metres (1.0) the speed term is ~1 % of a trained
    policy's return and the 7.6 % shorter path that the landscape study found is worth 4e-4 of
    it, below what either critic resolves (docs/BENCHMARKS.md); in centimetres (0.01, the
    default) the speed term is 1e4x larger and the distance terms 100x: the shortcut pays
    ~4 return against grasp / release errors of 3 return per 3 mm, and path and point accuracy
    weigh alike. ``eq7_in_metres`` gives the same episode's return as eq. 7 in metres."""
    success_closure: float = 0.2
    """The gripper counts as open at the end when the finger closure is below this fraction."""

    def points(self, demo: np.ndarray) -> PickPlacePoints:
        """Grasp, release and destination of a (T + 1, 7) demonstration."""
        demo = np.asarray(demo, np.float32)
        if demo.shape[0] - 1 != self.num_steps:
            raise ValueError(f"task.num_steps={self.num_steps} but the demo has {len(demo) - 1}")
        steps = np.linalg.norm(np.diff(demo[:, :3], axis=0), axis=-1).sum()
        return PickPlacePoints(
            grasp=jnp.asarray(demo[self.grasp_step, :3]),
            release=jnp.asarray(demo[self.release_step, :3]),
            destination=jnp.asarray(demo[-1, :3]),
            orientation=jnp.asarray(demo[:, 3:6]),
            path_length=jnp.asarray(steps),
        )

    def reward_terms(
        self, points: PickPlacePoints, t: Array, x: Array, xd: Array, info: dict
    ) -> dict[str, Array]:
        """Eq. 7 (plus the destination term) for arriving at the 7-D ``x`` at step ``t``, lengths
        in ``length_unit``."""
        u = self.length_unit
        pos = x[:3] / u
        points = points._replace(
            grasp=points.grasp / u, release=points.release / u, destination=points.destination / u
        )
        transporting = (t > self.grasp_step) & (t <= self.release_step)
        c1 = jnp.where(t == self.grasp_step, jnp.linalg.norm(pos - points.grasp), 0.0)
        c2 = jnp.where(t == self.release_step, jnp.linalg.norm(pos - points.release), 0.0)
        orient = jnp.linalg.norm(x[3:6] - points.orientation[t])
        near = jnp.linalg.norm(pos[:2] - points.release[:2]) < self.shelf_radius / u
        height = jnp.where(transporting & near, jnp.abs(pos[2] - points.release[2]), 0.0)
        held = info["grasped"] if "grasped" in info else jnp.ones(())
        terminal = jnp.where(t == self.num_steps, jnp.linalg.norm(pos - points.destination), 0.0)
        return {
            "grasp": -self.point_weight * c1,
            "release": -self.point_weight * c2,
            "orientation": -self.orient_weight * orient * self.dt,
            "height": -self.height_weight * height * self.dt,
            "hold": -self.hold_weight * jnp.where(transporting, 1.0 - held, 0.0) * self.dt,
            "control": -self.speed_weight * jnp.sum((xd[:3] / u) ** 2) * self.dt,
            "terminal": -self.goal_weight * terminal,
        }

    def eq7_in_metres(self, terms: dict[str, Array]) -> Array:
        """The return of ``reward_terms`` (summed over an episode) with lengths in metres: each
        term is linear in ``1 / length_unit`` (the speed term quadratic, orientation and hold
        free of lengths), so the metre return is a rescaling term by term."""
        u = self.length_unit
        power = {"orientation": 0, "hold": 0, "control": 2}
        return sum(v * u ** power.get(k, 1) for k, v in terms.items())

    def outcome(self, points: PickPlacePoints, positions: Array, info: dict) -> dict[str, Array]:
        """Success (object upright on the shelf within tolerance, gripper open) and distances."""
        pos = positions[:, :3]
        path = jnp.sum(jnp.linalg.norm(jnp.diff(pos, axis=0), axis=-1))
        opened = info["finger_closure"] < self.success_closure
        return {
            "success": (info["on_shelf"] * opened).astype(jnp.float32),
            "path_length": path,
            "path_ratio": path / points.path_length,
            "grasp_dist": jnp.linalg.norm(pos[self.grasp_step] - points.grasp),
            "release_dist": jnp.linalg.norm(pos[self.release_step] - points.release),
            "nonfinite": info["nonfinite"],
        }
