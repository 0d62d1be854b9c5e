"""Tests for hdmpjax.demo: the Demonstration type, file round trips, validation, generators."""

from pathlib import Path

import numpy as np
import pytest

from hdmpjax.demo import (
    DemoError,
    Demonstration,
    equal_height_lift,
    from_arrays,
    load_demo,
    poor_detour,
    save_demo,
    validate,
    viapoint_line,
    write_default_demos,
)
from hdmpjax.demo.generators import VIA_POINTS

GENERATORS = [viapoint_line, poor_detour, equal_height_lift]


def _full_demo() -> Demonstration:
    """A 3-D demo with a rotating orientation and a gripper that closes."""
    t = np.linspace(0.0, 1.0, 21)
    angle = np.pi * t
    quat = np.stack([np.cos(angle / 2), 0 * t, 0 * t, np.sin(angle / 2)], axis=1)
    quat[5] *= -1.0  # a sign flip that validate must undo
    pos = np.stack([0.1 * t, 0.05 * np.sin(t), 0.02 * t**2], axis=1)
    return from_arrays(t, pos, quat, (t > 0.5).astype(float))


def _assert_demo_equal(a: Demonstration, b: Demonstration, atol: float = 0.0) -> None:
    for name in ("time", "position", "orientation", "gripper"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            np.testing.assert_allclose(x, y, rtol=0.0, atol=atol, err_msg=name)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
@pytest.mark.parametrize("dims", [1, 2, 3])
def test_round_trip(tmp_path: Path, suffix: str, dims: int) -> None:
    full = _full_demo()
    demo = from_arrays(full.time, full.position[:, :dims], full.orientation, full.gripper)
    path = tmp_path / f"demo{suffix}"
    save_demo(demo, path)
    loaded = load_demo(path)
    assert loaded.num_dims == dims
    _assert_demo_equal(loaded, demo)


def test_round_trip_position_only(tmp_path: Path) -> None:
    demo = poor_detour()
    for name in ("d.csv", "d.npz"):
        save_demo(demo, tmp_path / name)
        _assert_demo_equal(load_demo(tmp_path / name), demo)


def test_quaternions_normalised_and_sign_continuous() -> None:
    t = np.linspace(0.0, 1.0, 6)
    quat = np.tile([2.0, 0.0, 0.0, 0.0], (6, 1))
    quat[2:4] *= -1.0
    demo = from_arrays(t, t[:, None] * 0.1, quat)
    np.testing.assert_allclose(demo.orientation, np.tile([1.0, 0, 0, 0], (6, 1)))
    assert np.all(np.sum(_full_demo().orientation[1:] * _full_demo().orientation[:-1], 1) > 0)


def test_properties_and_read_only() -> None:
    demo = viapoint_line()
    assert (demo.num_samples, demo.num_dims) == (101, 3)
    assert demo.duration == pytest.approx(1.0)
    assert demo.dt == pytest.approx(0.01)
    with pytest.raises(ValueError):
        demo.position[0, 0] = 1.0


def test_resample_keeps_endpoints_and_is_accurate() -> None:
    t = np.sort(np.random.default_rng(0).uniform(0.0, 1.6, 400))
    t[0], t[-1] = 0.0, 1.6
    angle = 0.8 * t
    quat = np.stack([np.cos(angle / 2), np.sin(angle / 2), 0 * t, 0 * t], axis=1)
    demo = from_arrays(t, np.stack([np.sin(t), 0.1 * t**2], axis=1), quat, t / 1.6)
    out = demo.resample(125.0)
    assert out.num_samples == 201
    np.testing.assert_allclose(np.diff(out.time), 1 / 125, rtol=1e-9)
    assert out.time[0] == t[0] and out.time[-1] == t[-1]
    np.testing.assert_array_equal(out.position[[0, -1]], demo.position[[0, -1]])
    np.testing.assert_allclose(out.position[:, 0], np.sin(out.time), atol=1e-4)
    np.testing.assert_allclose(out.gripper, out.time / 1.6, atol=1e-12)
    half = 0.4 * out.time  # slerp of a constant-rate rotation is exact
    np.testing.assert_allclose(
        out.orientation[:, :2], np.stack([np.cos(half), np.sin(half)], 1), atol=1e-12
    )


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _csv_rows(n: int = 6, start: int = 0) -> str:
    return "".join(f"{0.1 * i},{0.01 * i},0.0\n" for i in range(start, n))


CSV_CASES = {
    "nan": (
        "t,x,y\n" + _csv_rows(3) + "0.3,nan,0.0\n" + _csv_rows(6, 4),
        r"nan\.csv: column 'x' is not finite \(NaN\) at row 3 \(line 5\)",
    ),
    "three_samples": (
        "t,x,y\n" + _csv_rows(3),
        r"three_samples\.csv: too few samples: 3; .* at least MIN_SAMPLES = 5",
    ),
    "duplicated_time": ("t,x\n0,0\n0.1,0\n0.1,0\n0.2,0\n0.3,0\n", r"duplicated timestamp at row 2"),
    "decreasing_time": (
        "t,x\n0,0\n0.1,0\n0.2,0\n0.15,0\n0.3,0\n",
        r"decreasing timestamp at row 3",
    ),
    "unknown_column": ("t,x,speed\n" + _csv_rows(6), r"unknown column.*speed.*valid columns"),
    "missing_t": ("x,y\n0,0\n", r"missing required column 't'"),
    "missing_x": ("t,y\n0,0\n", r"missing required column 'x'"),
    "non_numeric": ("t,x\n0,0\n0.1,abc\n", r"line 3, column 'x': not a number: 'abc'"),
    "zero_quaternion": (
        "t,x,qw,qx,qy,qz\n" + "".join(f"{i},0,{int(i != 2)},0,0,0\n" for i in range(6)),
        r"zero-norm quaternion at row 2",
    ),
    "metre_jump": (
        "t,x\n0,0\n1,10\n2,20\n3,30\n4,40\n",
        r"jump.*row 1.*units\? positions must be metres",
    ),
    "gripper_range": (
        "t,x,gripper\n" + "".join(f"{i},0,{i}\n" for i in range(6)),
        r"gripper: value at row 2 is outside \[0, 1\]",
    ),
    "partial_quaternion": ("t,x,qw\n0,0,1\n", r"orientation needs all of"),
}


@pytest.mark.parametrize("case", sorted(CSV_CASES))
def test_bad_csv_raises(tmp_path: Path, case: str) -> None:
    text, message = CSV_CASES[case]
    path = _write(tmp_path / f"{case}.csv", text)
    with pytest.raises(DemoError, match=message):
        load_demo(path)


FILE_CASES = {
    "binary.csv": (
        b"\xcc\x01\xff" * 40,
        r"binary\.csv: not a text CSV file \(byte 0xcc at offset 0",
    ),
    "nul.csv": (b"t,x\n0,\x000\n", r"nul\.csv: not a text CSV file \(it contains NUL bytes\)"),
    "empty.csv": (b"", r"empty\.csv: empty file"),
    "blank.csv": (b"\n  \n\r\n", r"blank\.csv: empty file"),
    "commas.csv": (b",,\n,\n", r"commas\.csv: no header row"),
    "empty.npz": (b"", r"empty\.npz: empty file"),
    "header_only.csv": (
        b"t,x,y\n",
        r"header_only\.csv: too few samples: 0; .* at least MIN_SAMPLES",
    ),
    "inf.csv": (
        ("t,x,y,z\n" + "".join(f"{i},0,0,{'-inf' if i == 7 else 0}\n" for i in range(9))).encode(),
        r"inf\.csv: column 'z' is not finite \(-inf\) at row 7 \(line 9\)",
    ),
}


@pytest.mark.parametrize("name", sorted(FILE_CASES))
def test_file_errors_name_the_file_and_the_fault(tmp_path: Path, name: str) -> None:
    data, message = FILE_CASES[name]
    (tmp_path / name).write_bytes(data)
    with pytest.raises(DemoError, match=message):
        load_demo(tmp_path / name)


def test_a_bom_is_dropped(tmp_path: Path) -> None:
    path = _write(tmp_path / "bom.csv", "\ufefft,x\n" + _csv_rows(6).replace(",0.0\n", "\n"))
    assert load_demo(path).num_samples == 6


def test_npz_validation_errors_name_the_file_and_column(tmp_path: Path) -> None:
    t = np.linspace(0, 1, 6)
    position = np.zeros((6, 3))
    position[4, 1] = np.nan
    np.savez(tmp_path / "nan.npz", time=t, position=position)
    with pytest.raises(
        DemoError, match=r"nan\.npz: position: column 'y' is not finite \(NaN\) at row 4"
    ):
        load_demo(tmp_path / "nan.npz")
    np.savez(tmp_path / "short.npz", time=t[:2], position=position[:2])
    with pytest.raises(DemoError, match=r"short\.npz: too few samples: 2; .* MIN_SAMPLES = 5"):
        load_demo(tmp_path / "short.npz")


def test_bad_npz_keys(tmp_path: Path) -> None:
    t = np.linspace(0, 1, 6)
    np.savez(tmp_path / "extra.npz", time=t, position=t[:, None], velocity=t)
    with pytest.raises(DemoError, match=r"unknown key.*velocity.*valid keys"):
        load_demo(tmp_path / "extra.npz")
    np.savez(tmp_path / "no_time.npz", position=t[:, None])
    with pytest.raises(DemoError, match=r"missing required key 'time'"):
        load_demo(tmp_path / "no_time.npz")


def test_unknown_suffix_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DemoError, match=r"unknown suffix '\.json'"):
        load_demo(_write(tmp_path / "demo.json", "{}"))
    missing = tmp_path / "nowhere.npz"
    with pytest.raises(DemoError, match=r"nowhere\.npz: no such file"):
        load_demo(missing)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"position": np.zeros((6, 4))}, r"D in 1\.\.3"),
        ({"position": np.zeros((5, 2))}, r"position: expected shape \(6, D\)"),
        ({"orientation": np.ones((6, 3))}, r"orientation: expected shape \(6, 4\)"),
        ({"gripper": np.zeros(5)}, r"gripper: expected shape"),
        ({"time": np.array([0, 1, 2, 3, 4, np.inf])}, r"time is not finite \(inf\) at row 5"),
        ({"orientation": np.full((6, 4), np.nan)}, r"orientation: column 'qw' is not finite"),
    ],
)
def test_bad_arrays_raise(kwargs: dict, message: str) -> None:
    fields = {"time": np.arange(6.0), "position": np.zeros((6, 2)), **kwargs}
    with pytest.raises(DemoError, match=message):
        validate(Demonstration(**fields))


def test_resample_rejects_bad_rate() -> None:
    with pytest.raises(DemoError, match="rate_hz"):
        viapoint_line().resample(0.0)


@pytest.mark.parametrize("generator", GENERATORS)
def test_generators_reproducible_and_at_rest(generator) -> None:
    a, b, c = generator(0), generator(0), generator(1)
    _assert_demo_equal(a, b)
    assert not np.array_equal(a.position, c.position)
    velocity = np.gradient(a.position, a.time, axis=0)
    peak = np.max(np.linalg.norm(velocity, axis=1))
    assert np.linalg.norm(velocity[0]) < 0.01 * peak
    assert np.linalg.norm(velocity[-1]) < 0.01 * peak


def test_viapoint_line_misses_both_via_points() -> None:
    for seed in range(5):
        demo = viapoint_line(seed)
        assert demo.num_samples == 101 and demo.dt == pytest.approx(0.01)
        np.testing.assert_allclose(demo.position[0], [0.0, -0.15, 0.15])
        np.testing.assert_allclose(demo.position[-1], [-0.25, 0.05, 0.0])
        for index, point in VIA_POINTS:
            assert np.linalg.norm(demo.position[index] - np.array(point)) >= 0.03


def test_poor_detour_is_long() -> None:
    demo = poor_detour()
    assert demo.num_samples == 201 and demo.duration == pytest.approx(1.6)
    np.testing.assert_allclose(demo.position[[0, -1]], [[0, 0, 0], [0.2, 0.1, 0.05]], atol=1e-12)
    path = np.sum(np.linalg.norm(np.diff(demo.position, axis=0), axis=1))
    assert path >= 1.5 * np.linalg.norm(demo.position[-1] - demo.position[0])


def test_equal_height_lift() -> None:
    demo = equal_height_lift()
    assert demo.num_samples == 151
    z = demo.position[:, 2]
    assert z[0] == pytest.approx(0.05) and z[-1] == pytest.approx(0.05)
    assert z.max() - 0.05 == pytest.approx(0.1, abs=0.003)
    np.testing.assert_allclose(demo.position[:, 1], 0.0)


def test_write_default_demos(tmp_path: Path) -> None:
    paths = write_default_demos(tmp_path)
    assert sorted(p.name for p in paths) == ["example.csv", "poor_detour.npz", "viapoint_line.npz"]
    example = load_demo(tmp_path / "example.csv")
    assert example.orientation is None
    np.testing.assert_array_equal(example.gripper[[0, -1]], [0.0, 1.0])
    np.testing.assert_array_equal(example.position, load_demo(paths[1]).position)


def test_committed_demo_files_load() -> None:
    """The committed demo files are the generators' output. Not bit for bit: numpy's SIMD sin /
    cos differ by an ulp between CPUs (AMD EPYC vs the machine that wrote them: 5.6e-17 m)."""
    demos = Path(__file__).resolve().parents[1] / "experiments" / "demos"
    _assert_demo_equal(load_demo(demos / "viapoint_line.npz"), viapoint_line(0), atol=1e-12)
    _assert_demo_equal(load_demo(demos / "poor_detour.npz"), poor_detour(0), atol=1e-12)
    assert load_demo(demos / "example.csv").gripper is not None
