"""``env.impl="auto"``, the default: MJX-Warp on a GPU that has warp-lang, MJX-JAX elsewhere,
resolved before a run writes its config.json, so that the file names the backend it ran on."""

import dataclasses
import json

import pytest

from hdmpjax import registry
from hdmpjax.commands.train import backend_note
from hdmpjax.envs.scene_config import (
    SceneConfig,
    auto_impl,
    for_batch,
    resolve_scenes,
    warp_installed,
)


def test_auto_picks_warp_only_on_a_gpu_that_has_it():
    assert auto_impl("gpu", warp_available=True) == "warp"
    assert auto_impl("gpu", warp_available=False) == "jax"
    assert auto_impl("cpu", warp_available=True) == "jax"
    assert auto_impl("tpu", warp_available=True) == "jax"


def test_every_experiments_scene_is_resolved_when_loaded():
    """On this CPU machine ``auto`` is MJX-JAX; an explicit choice is kept as given."""
    for name in registry.EXPERIMENTS:
        _, cfg = registry.load(name)
        if hasattr(cfg, "env"):
            assert cfg.env.impl == "jax", (name, cfg.env.impl)
    assert registry.load("pickplace", ["env.impl=jax"])[1].env.impl == "jax"
    assert for_batch(SceneConfig(), 8).impl == "jax"  # sized after it is resolved
    assert resolve_scenes(SceneConfig(impl="warp")).impl == "warp"


def test_the_backend_is_named_and_a_gpu_without_warp_is_told_how_to_get_it():
    _, cfg = registry.load("pickplace")
    assert backend_note(cfg, cpu=True) == "physics: MJX-JAX (env.impl=jax)"
    on_gpu = backend_note(cfg, cpu=False)
    if warp_installed():
        assert on_gpu == "physics: MJX-JAX (env.impl=jax)"
    else:
        assert "pip install -e '.[warp]'" in on_gpu
    assert backend_note(registry.load("viapoint")[1], cpu=True) is None


def test_a_first_warp_run_is_told_of_the_kernel_build(tmp_path, monkeypatch):
    cfg = registry.load("pickplace", ["env.impl=jax"])[1]
    warp = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, impl="warp"))
    monkeypatch.setenv("WARP_CACHE_PATH", str(tmp_path / "cache"))
    assert "builds its kernels at first use" in backend_note(warp, cpu=False)
    (tmp_path / "cache" / "1.18.0").mkdir(parents=True)
    assert backend_note(warp, cpu=False) == "physics: MJX-Warp (env.impl=warp)"


@pytest.mark.skipif(warp_installed(), reason="warp-lang is installed here")
def test_warp_without_warp_lang_is_named_before_writing_anything(tmp_path):
    from hdmpjax import cli

    out = tmp_path / "run"
    with pytest.raises(SystemExit) as err:
        cli.main(["train", "pickplace", "--set", "env.impl=warp", "--out", str(out)])
    assert "env.impl=warp needs MuJoCo Warp's warp-lang" in str(err.value.code)
    assert not out.exists()


def test_a_run_directory_records_the_resolved_backend(tmp_path):
    """A config built in Python (``impl="auto"``, unresolved) is written with the backend it
    resolves to here, so config.json says what the run stepped on."""
    from hdmpjax.training import rundir, runner
    from hdmpjax.training.pickplace import PickPlaceConfig

    cfg = PickPlaceConfig()
    assert cfg.env.impl == "auto"
    out = tmp_path / "run"
    runner.prepare_run_dir(cfg, out, False, {"experiment": "pickplace", "overrides": []}, [])
    try:
        assert json.loads((out / "config.json").read_text())["env"]["impl"] == "jax"
    finally:
        rundir.RunLock.release_held(out)


def test_eval_of_a_run_it_cannot_restore_names_the_run_and_where_its_result_is(tmp_path):
    """``hdmpjax eval`` of an ``improve`` run (no checkpoint restore for that experiment) exits
    with a line naming the experiment, the run and its summary.json, before any backend check."""
    from hdmpjax import cli
    from hdmpjax.training import rundir, runner
    from hdmpjax.training.reach import ReachConfig

    out = tmp_path / "run"
    runner.prepare_run_dir(ReachConfig(), out, False, {"experiment": "improve", "overrides": []})
    rundir.RunLock.release_held(out)
    with pytest.raises(SystemExit) as err:
        cli.main(["eval", str(out)])
    message = str(err.value.code)
    assert message.startswith("error: eval restores pick-and-place runs")
    assert f"improve run {out} is in its summary.json" in message
