"""RTDE recording import / export."""

import numpy as np
import pytest

from hdmpjax.demo import DemoError
from hdmpjax.demo.rtde import (
    is_rtde_csv,
    load_rtde_csv,
    quat_to_rotvec,
    rotvec_to_quat,
    save_rtde_csv,
)
from hdmpjax.demo.ur3_demos import pick_and_place

POSE = [f"actual_TCP_pose_{i}" for i in range(6)]


def test_rotvec_quaternion_round_trip_including_small_and_half_turn_angles():
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(50, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([[0.0, 1e-9, 1e-4, np.pi - 1e-6], rng.uniform(0, np.pi, 46)])
    r = axes * angles[:, None]
    np.testing.assert_allclose(quat_to_rotvec(rotvec_to_quat(r)), r, atol=1e-6)
    # a quarter turn about z
    np.testing.assert_allclose(
        rotvec_to_quat([0, 0, np.pi / 2]), [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], atol=1e-12
    )


def test_export_then_import_reproduces_the_demo(tmp_path):
    demo = pick_and_place(0)
    path = tmp_path / "rec.csv"
    save_rtde_csv(demo, path)
    back = load_rtde_csv(path, gripper_column="gripper", rate_hz=None)
    np.testing.assert_allclose(back.position, demo.position, atol=1e-12)
    # same rotation: q and -q are equal; compare |<q1, q2>| = 1
    dots = np.abs(np.sum(back.orientation * demo.orientation, axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-9)
    np.testing.assert_allclose(back.gripper, demo.gripper)


def test_500hz_comma_separated_recording_is_resampled_to_125hz(tmp_path):
    t = np.arange(0, 1.0 + 1e-9, 0.002) + 1234.5  # e-Series rate, absolute controller time
    x = 0.3 + 0.1 * t - 0.1 * t[0]
    lines = [
        "timestamp,actual_TCP_pose_0,actual_TCP_pose_1,actual_TCP_pose_2,"
        "actual_TCP_pose_3,actual_TCP_pose_4,actual_TCP_pose_5,other"
    ]
    lines += [f"{a},{b},0.1,0.2,0.0,3.14,0.0,7" for a, b in zip(t, x, strict=True)]
    path = tmp_path / "rec.csv"
    path.write_text("\n".join(lines) + "\n")
    demo = load_rtde_csv(path)
    assert demo.num_samples == 126 and abs(demo.dt - 0.008) < 1e-9
    assert demo.time[0] == 0.0
    np.testing.assert_allclose(demo.position[-1], [0.4, 0.1, 0.2], atol=1e-9)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("timestamp actual_TCP_pose_0\n0 1\n", "missing RTDE column"),
        (
            "timestamp "
            + " ".join(f"actual_TCP_pose_{i}" for i in range(6))
            + "\n"
            + "0 0 0 0 0 0 0\n" * 2
            + "0.016 nan 0 0 0 0 0\n",
            r"bad\.csv: column 'actual_TCP_pose_0' is not finite \(NaN\) at row 2 \(line 4\)",
        ),
        (
            "timestamp " + " ".join(f"actual_TCP_pose_{i}" for i in range(6)) + "\n0 a 0 0 0 0 0\n",
            "line 2: non-numeric",
        ),
    ],
)
def test_bad_recordings_name_the_problem(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DemoError, match=message):
        load_rtde_csv(path)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"", r"rec\.csv: empty file"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", r"rec\.csv: not a text CSV file"),
        (b"\xff\xfe\x00t", r"rec\.csv: not a text CSV file \(byte 0xff at offset 0"),
    ],
)
def test_empty_or_binary_recordings_name_the_file(tmp_path, data, message):
    path = tmp_path / "rec.csv"
    path.write_bytes(data)
    with pytest.raises(DemoError, match=message):
        load_rtde_csv(path)
    assert not is_rtde_csv(path)


def test_missing_recording_and_validation_errors_name_the_file(tmp_path):
    with pytest.raises(DemoError, match=r"nowhere\.csv: no such file"):
        load_rtde_csv(tmp_path / "nowhere.csv")
    path = tmp_path / "short.csv"
    path.write_text("timestamp " + " ".join(POSE) + "\n" + "0 0 0 0 0 0 0\n")
    with pytest.raises(DemoError, match=r"short\.csv: too few samples: 1; .* MIN_SAMPLES = 5"):
        load_rtde_csv(path)
    assert is_rtde_csv(path) and not is_rtde_csv(tmp_path / "nowhere.csv")


def test_named_gripper_column_must_exist(tmp_path):
    path = tmp_path / "rec.csv"
    save_rtde_csv(pick_and_place(0), path)
    with pytest.raises(DemoError, match="'vacuum'"):
        load_rtde_csv(path, gripper_column="vacuum")


def test_export_writes_a_runs_learned_reference_in_rtde_columns_at_125_hz(tmp_path):
    from hdmpjax import cli
    from hdmpjax.demo import ur3_demos
    from hdmpjax.demo.rtde import load_rtde_csv
    from hdmpjax.tasks.ur3_plant import pose_reference

    demo = ur3_demos.pick_and_place()
    ref = np.asarray(pose_reference(demo.position, demo.orientation, demo.gripper))
    np.savez(tmp_path / "trajectories.npz", learned_reference=np.stack([ref, ref])[:, :300])
    cli.main(["export", str(tmp_path), "--seed-index", "1", "--out", str(tmp_path / "out.csv")])
    back = load_rtde_csv(tmp_path / "out.csv", "gripper", rate_hz=None)
    assert back.num_samples == 300 and np.allclose(np.diff(back.time), 1 / 125)
    np.testing.assert_allclose(back.position, demo.position[:300], atol=1e-6)
    dots = np.abs(np.sum(back.orientation * demo.orientation[:300], axis=1))
    assert np.all(dots > 1 - 1e-6)
    np.testing.assert_allclose(back.gripper, demo.gripper[:300], atol=1e-6)
    with pytest.raises(SystemExit, match="out of range"):
        cli.main(["export", str(tmp_path), "--seed-index", "2"])
