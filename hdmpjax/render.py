"""Video of a pick-and-place episode: C MuJoCo playback rendered by ``mujoco.Renderer``.

Host-side only (I/O, a Python loop): the 7-D reference (x, y, z, q1, q2, q3, e) of a DMP, or of
the demonstration, is turned into the env's 8-D actions, replayed through C MuJoCo with the env's
own IK / servo controller (``hdmpjax.envs.ur3_cplayback.playback``), and every ``every``-th
125 Hz control step is rendered offscreen from a fixed free camera.

GL backend (headless): ``MUJOCO_GL`` is read once, when ``mujoco`` is first imported. Unless the
user has set it, importing this module (before anything imports mujoco) sets it to ``egl`` when a
``libEGL`` is found, else to ``osmesa``. EGL through libglvnd takes the NVIDIA driver on GPU
machines and Mesa's software rasteriser (llvmpipe) on CPU-only ones (Debian: ``libegl1
libegl-mesa0 libgl1-mesa-dri``, present on the project's machines); OSMesa (``libosmesa6``) is
the fallback. ``.ci/run`` checks that a context can be made and apt-installs the EGL packages if
not. Video: raw RGB frames written by ``imageio_ffmpeg.write_frames`` (its ffmpeg binary, libx264,
yuv420p), ``pip install "hdmpjax[render]"``.
"""

from __future__ import annotations

import ctypes.util
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from hdmpjax.envs.ur3_pickplace import UR3PickPlace

CAMERA = {"lookat": (0.2, 0.03, 0.13), "distance": 1.2, "azimuth": -20.0, "elevation": -52.0}
"""Free camera that sees the arm, the object's start and the shelf (mujoco.MjvCamera fields)."""

INSTALL_HINT = 'pip install "hdmpjax[render]"'


def select_gl_backend() -> str:
    """Sets ``MUJOCO_GL`` (egl if libEGL is found, else osmesa) unless the user set it; returns it.

    Raises:
      RuntimeError: ``mujoco`` was already imported without ``MUJOCO_GL`` on a Linux machine
        without a display, so it has bound GLFW, which cannot open a headless context.
    """
    if "MUJOCO_GL" in os.environ:
        return os.environ["MUJOCO_GL"]
    headless = sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )
    if "mujoco" in sys.modules and headless:
        raise RuntimeError(
            "mujoco was imported before hdmpjax.render could choose a headless GL backend: set "
            "MUJOCO_GL=egl (or osmesa) in the environment, or import hdmpjax.render first"
        )
    if not headless:
        return ""
    backend = "egl" if ctypes.util.find_library("EGL") else "osmesa"
    if backend == "osmesa" and not ctypes.util.find_library("OSMesa"):
        backend = "egl"  # neither found: let mujoco's EGL error name the missing library
    os.environ["MUJOCO_GL"] = backend
    return backend


if "mujoco" not in sys.modules:  # importing this module first is enough to pick the backend
    select_gl_backend()


def reference_actions(reference: np.ndarray) -> np.ndarray:
    """(T, 7) option variables (x, y, z, q1, q2, q3, e) -> (T, 8) env actions (pos, wxyz, e)."""
    from hdmpjax.tasks.ur3_plant import vector_to_quat

    reference = np.asarray(reference, np.float64)
    quat = np.asarray(vector_to_quat(reference[:, 3:6]), np.float64)
    return np.concatenate([reference[:, :3], quat, reference[:, 6:7]], axis=1)


def frames(
    env: UR3PickPlace,
    actions: np.ndarray,
    object_pos: np.ndarray | None,
    every: int = 5,
    width: int = 640,
    height: int = 480,
    camera: dict | None = None,
) -> np.ndarray:
    """Plays actions (T, 8) through C MuJoCo from the home keyframe, rendering every ``every``-th
    control step (0, every, 2 every, ...) from a fixed free camera.

    Returns:
      (ceil(T / every), height, width, 3) uint8 RGB frames.
    """
    select_gl_backend()
    import mujoco

    from hdmpjax.envs.ur3_cplayback import playback

    model = env.mj_model
    glob = model.vis.global_  # the offscreen buffer must hold the frame (visual only)
    glob.offwidth, glob.offheight = max(glob.offwidth, width), max(glob.offheight, height)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    for key, value in (CAMERA if camera is None else camera).items():
        setattr(cam, key, value)
    option = mujoco.MjvOption()
    option.geomgroup[:4] = 1  # the arm and gripper geoms are in group 3
    out = []
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as err:  # ImportError, mujoco.FatalError, ... from the GL platform
        reason = (str(err).strip().splitlines() or [type(err).__name__])[-1].rstrip(".")
        raise RuntimeError(
            f"no offscreen OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}): "
            f"{reason}. Headless rendering needs EGL (Debian: apt-get install libegl1 "
            "libegl-mesa0 libgl1-mesa-dri) or OSMesa (libosmesa6, MUJOCO_GL=osmesa)"
        ) from err
    try:

        def on_step(t: int, data: mujoco.MjData) -> None:
            if t % every == 0:
                renderer.update_scene(data, camera=cam, scene_option=option)
                out.append(renderer.render().copy())

        playback(env, actions, object_pos, on_step=on_step)
    finally:
        renderer.close()  # explicitly: EGL's __del__ at interpreter exit prints tracebacks
    return np.stack(out).astype(np.uint8)


def _imageio_ffmpeg():
    """The imageio_ffmpeg module; RuntimeError naming the extra if it is missing."""
    try:
        import imageio_ffmpeg
    except ImportError as err:
        raise RuntimeError(f"writing MP4 needs imageio-ffmpeg: {INSTALL_HINT}") from err
    return imageio_ffmpeg


def ffmpeg_exe() -> str:
    """The ffmpeg binary of imageio-ffmpeg; RuntimeError naming the extra if it is missing."""
    return _imageio_ffmpeg().get_ffmpeg_exe()


def write_mp4(frames: np.ndarray, path: str | Path, fps: float = 25.0) -> Path:
    """Writes (N, H, W, 3) uint8 frames as an H.264 MP4 (libx264 at its default CRF, yuv420p,
    odd sizes padded to even, moov atom first) through ``imageio_ffmpeg.write_frames``.

    Raises:
      RuntimeError: imageio-ffmpeg is missing, or ffmpeg stopped or wrote no file (its own
        messages go to stderr).
    """
    write_frames = _imageio_ffmpeg().write_frames
    frames = np.ascontiguousarray(frames, np.uint8)
    _, h, w, _ = frames.shape
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)  # a failed ffmpeg must not leave an older video in place
    writer = write_frames(
        str(path),
        (w, h),
        fps=fps,
        codec="libx264",
        quality=None,  # no -crf: libx264's default
        macro_block_size=1,  # no rescaling; the pad filter below makes the size even
        ffmpeg_log_level="error",
        output_params=["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-movflags", "+faststart"],
    )
    try:
        writer.send(None)
        for frame in frames:
            writer.send(frame)
    except OSError as err:
        raise RuntimeError(f"ffmpeg failed: {err}") from err
    finally:
        writer.close()  # waits for ffmpeg to finish the file
    if not path.is_file() or path.stat().st_size == 0:
        raise RuntimeError(f"ffmpeg wrote no video to {path} (its messages are above)")
    return path


def strip_indices(num_frames: int, n: int) -> np.ndarray:
    """n frame indices spread evenly from the first to the last frame."""
    return np.unique(np.linspace(0, num_frames - 1, min(n, num_frames)).round().astype(int))


def write_strip(frames: np.ndarray, path: str | Path, n: int = 6) -> Path:
    """Writes n key frames side by side as one PNG (width n * W)."""
    import matplotlib.image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    strip = np.concatenate(list(frames[strip_indices(len(frames), n)]), axis=1)
    matplotlib.image.imsave(path, strip)
    return path
