"""The ``hdmpjax`` command line (in-process)."""

import json

import pytest

from hdmpjax import cli


def test_fit_reports_sub_millimetre_reproduction(capsys):
    cli.main(["fit", "experiments/demos/example.csv"])
    report = json.loads(capsys.readouterr().out)
    assert report["samples"] == 201 and report["rmse_m"] < 1e-3


def test_fit_reads_an_rtde_recording(capsys):
    cli.main(["fit", "experiments/demos/rtde_example.csv", "--gripper-column", "gripper"])
    report = json.loads(capsys.readouterr().out)
    assert report["samples"] == 401 and report["rmse_m"] < 1e-3


def test_fit_bad_demo_exits_with_a_message_naming_the_problem(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,0\n0.1,nan\n0.2,0\n0.3,0\n0.4,0\n0.5,0\n")
    with pytest.raises(SystemExit, match="NaN"):
        cli.main(["fit", str(bad)])


def test_unknown_experiment_is_named(monkeypatch):
    with pytest.raises(SystemExit, match="unknown experiment 'nope'; available: .*viapoint"):
        cli.main(["train", "nope"])


def test_unknown_override_stops_before_compiling():
    with pytest.raises(SystemExit, match="unknown config key 'train.bogus'"):
        cli.main(["train", "viapoint", "--set", "train.bogus=1"])


def test_bench_runs_each_suites_script_and_names_an_unknown_one(capsys, monkeypatch):
    """``hdmpjax bench SUITE`` hands its options to that suite's script (``--help`` shows the
    script's own description); a suite there is not is named with the ones there are."""
    monkeypatch.setattr("sys.path", list(__import__("sys").path))  # the scripts' folder added
    for suite, first_line in (
        ("physics", "Physics and control throughput of the UR3 pick-place env"),
        ("pickplace", "Pick-and-place training throughput against batch"),
    ):
        with pytest.raises(SystemExit) as done:
            cli.main(["bench", suite, "--help"])
        assert done.value.code == 0
        assert first_line in capsys.readouterr().out
    with pytest.raises(SystemExit, match="unknown bench suite 'gpu'; choose from dmp, physics"):
        cli.main(["bench", "gpu"])
