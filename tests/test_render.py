"""``hdmpjax render``: MP4 + key-frame strip of a pick-and-place episode (headless GL).

The renders run ``hdmpjax render`` in a subprocess: ``MUJOCO_GL`` must be chosen before
``mujoco`` is imported, and other test modules have imported it in this process already. A GL
failure fails these tests (it is never skipped); a missing imageio-ffmpeg skips the video tests
unless ``HDMPJAX_REQUIRE_RENDER=1`` (set by ``.ci/run``, which installs the extra).
"""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
W, H = 160, 120

needs_ffmpeg = pytest.mark.skipif(
    importlib.util.find_spec("imageio_ffmpeg") is None
    and os.environ.get("HDMPJAX_REQUIRE_RENDER") != "1",
    reason='imageio-ffmpeg is not installed: pip install "hdmpjax[render]"',
)


def _render(*args: str) -> dict:
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    cmd = [sys.executable, "-m", "hdmpjax", "render", *args, "--width", str(W), "--height", str(H)]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, f"render failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout[proc.stdout.index("{") :])


def _decode(path: Path) -> np.ndarray:
    """The MP4's frames (N, H, W, 3), decoded by the same ffmpeg binary."""
    from hdmpjax.render import ffmpeg_exe

    cmd = [ffmpeg_exe(), "-v", "error", "-i", str(path), "-f", "rawvideo", "-pix_fmt", "rgb24", "-"]
    raw = subprocess.run(cmd, capture_output=True, check=True).stdout
    return np.frombuffer(raw, np.uint8).reshape(-1, H, W, 3)


def _assert_moving_and_not_blank(frames: np.ndarray) -> None:
    frames = np.asarray(frames, np.float64)
    assert all(f.std() > 20.0 for f in frames), "a blank frame"
    assert np.abs(frames[-1] - frames[0]).mean() > 0.5, "the arm did not move"


@needs_ffmpeg
def test_render_demo_writes_mp4_and_strip(tmp_path):
    out = tmp_path / "demo.mp4"
    report = _render("--demo", "case1", "--max-steps", "60", "--frames", "4", "--out", str(out))
    assert report["control_steps"] == 60 and report["frames"] == 12  # every 5th of 60 steps
    data = out.read_bytes()
    assert len(data) > 2000 and data[4:8] == b"ftyp"
    video = _decode(out)
    assert len(video) == 12
    _assert_moving_and_not_blank(video)
    strip = matplotlib.image.imread(tmp_path / "demo_strip.png")
    assert strip.shape[:2] == (H, 4 * W)
    _assert_moving_and_not_blank(np.split((strip[..., :3] * 255).round(), 4, axis=1))


def _fake_run(run: Path, keys: dict) -> Path:
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"experiment": "pickplace", "overrides": []}))
    (run / "summary.json").write_text(json.dumps({"case": 1}))
    np.savez(run / "trajectories.npz", **keys)
    return run


@needs_ffmpeg
def test_render_run_replays_the_learned_reference_of_the_chosen_seed(tmp_path):
    from hdmpjax.demo import ur3_demos
    from hdmpjax.tasks.ur3_plant import pose_reference

    demo = np.load(ROOT / "experiments" / "demos" / "ur3_pickplace_case2.npz")
    ref = np.asarray(pose_reference(demo["position"], demo["orientation"], demo["gripper"]))
    run = _fake_run(
        tmp_path / "run",
        {
            "demo": ref,
            "learned": ref[None].repeat(2, 0),
            "learned_reference": np.stack([ref * np.nan, ref]),  # seed 0 would not render
            "learned_object_start": np.stack([np.zeros(3), np.asarray(ur3_demos.OBJECT_CASE2)]),
        },
    )
    report = _render(str(run), "--seed-index", "1", "--max-steps", "30", "--frames", "3")
    assert report["frames"] == 6 and (run / "render.mp4").stat().st_size > 1000
    strip = matplotlib.image.imread(run / "render_strip.png")
    assert strip.shape[:2] == (H, 3 * W)


def _main(argv):
    from hdmpjax.commands import render

    return render.main(argv)


def test_run_without_trajectories_is_named(tmp_path):
    (tmp_path / "run").mkdir()
    with pytest.raises(SystemExit, match="has no trajectories.npz"):
        _main([str(tmp_path / "run")])


def test_old_run_without_learned_reference_says_to_retrain(tmp_path):
    run = _fake_run(tmp_path / "old", {"demo": np.zeros((5, 7)), "learned": np.zeros((1, 5, 7))})
    with pytest.raises(SystemExit, match="no 'learned_reference'.*re-run the training"):
        _main([str(run)])


def test_cli_passes_leading_options_to_the_script():
    from hdmpjax import cli

    with pytest.raises(SystemExit, match="nope: no such file"):
        cli.main(["render", "--demo", "nope"])


def test_missing_imageio_ffmpeg_names_the_extra(monkeypatch):
    from hdmpjax import render

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import now raises ImportError
    with pytest.raises(RuntimeError, match=r'pip install "hdmpjax\[render\]"'):
        render.write_mp4(np.zeros((2, 8, 8, 3), np.uint8), "unused.mp4")


def test_strip_takes_first_and_last_frame():
    from hdmpjax.render import strip_indices

    np.testing.assert_array_equal(strip_indices(12, 4), [0, 4, 7, 11])
    np.testing.assert_array_equal(strip_indices(2, 6), [0, 1])
