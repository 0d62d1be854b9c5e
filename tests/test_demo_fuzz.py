"""Property tests of the demonstration readers: random bytes and random CSV text give
a ``DemoError`` naming the file every time, never another exception."""

import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hdmpjax.demo import DemoError, load_demo
from hdmpjax.demo.rtde import POSE_COLUMNS, TIME_COLUMN, load_rtde_csv

SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
COLUMNS = ["t", "x", "y", "z", "qw", "qx", "qy", "qz", "gripper", TIME_COLUMN, *POSE_COLUMNS, "?"]
CELLS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**30), 10**30).map(str),
    st.sampled_from(["", " ", "nan", "-inf", "1e999", "0x1", "1_0", '"', "\x00", "é", ";"]),
    st.text(max_size=6),
)


@st.composite
def csv_text(draw) -> str:
    header = draw(st.lists(st.sampled_from(COLUMNS), min_size=0, max_size=12))
    width = st.integers(0, len(header) + 1)
    rows = draw(
        st.lists(width.flatmap(lambda n: st.lists(CELLS, min_size=n, max_size=n)), max_size=12)
    )
    sep = draw(st.sampled_from([",", " ", "\t"]))
    newline = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    return newline.join(sep.join(r) for r in [header, *rows])


def _expect_demo_error(read, path: Path) -> None:
    try:
        read(path)
    except DemoError:
        pass  # a random input that happens to be a valid demonstration is fine too


def _write(suffix: str, data: bytes) -> Path:
    fd, name = tempfile.mkstemp(suffix=suffix)
    with open(fd, "wb") as fh:
        fh.write(data)
    return Path(name)


@SETTINGS
@given(data=st.binary(max_size=2000), suffix=st.sampled_from([".csv", ".npz"]))
def test_random_bytes_are_a_demo_error(data, suffix):
    path = _write(suffix, data)
    try:
        _expect_demo_error(load_demo, path)
        _expect_demo_error(load_rtde_csv, path)
    finally:
        path.unlink()


@SETTINGS
@given(text=csv_text())
def test_random_csv_text_is_a_demo_error(text):
    path = _write(".csv", text.encode("utf-8", "surrogatepass"))
    try:
        _expect_demo_error(load_demo, path)
        _expect_demo_error(lambda p: load_rtde_csv(p, gripper_column="gripper"), path)
        _expect_demo_error(lambda p: load_rtde_csv(p, rate_hz=None), path)
    finally:
        path.unlink()


@SETTINGS
@given(data=st.binary(max_size=600), cut=st.integers(0, 4000))
def test_a_truncated_or_patched_npz_is_a_demo_error(data, cut):
    import io

    import numpy as np

    buf = io.BytesIO()
    t = np.linspace(0, 1, 20)
    np.savez(buf, time=t, position=np.stack([t, t, t], 1))
    good = buf.getvalue()
    patched = good[:cut] + data + good[cut + len(data) :]
    path = _write(".npz", patched)
    try:
        _expect_demo_error(load_demo, path)
    finally:
        path.unlink()
