"""The episodes of an iteration spread over several devices (``train.devices``,
``training.devices``): on 4 CPU devices (``--xla_force_host_platform_device_count``, in a
subprocess, since XLA reads the flag once per process) an HRL chunk and a CMA-ES iteration give
what one device gives for the same seeds and episodes, a carry saved on 4 devices resumes on 2
and goes on as the one-device run does, and a batch that does not divide is refused by name."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hdmpjax.overrides import ConfigError, apply_overrides
from hdmpjax.training import devices
from hdmpjax.training.viapoint import ViaPointConfig

ROOT = Path(__file__).resolve().parents[1]
SETS = ["seeds=2", "pretrain_iters=500", "goal_copies=1", "train.num_envs=4",
        "train.iterations=2", "train.iterations_per_chunk=1", "train.sub_updates=2",
        "train.meta_updates=2", "train.actor_delay=0", "train.sub_buffer=2000",
        "train.meta_buffer=200"]  # fmt: skip

SCRIPT = r"""
import json, sys, tempfile
import jax, numpy as np
from hdmpjax.demo.generators import viapoint_line
from hdmpjax.overrides import ConfigError, apply_overrides
from hdmpjax.training import checkpoint
from hdmpjax.training.builder import make_run
from hdmpjax.training.viapoint import ViaPointConfig

sets = json.loads(sys.argv[1])
demo = viapoint_line(0).position
keys = jax.random.split(jax.random.PRNGKey(0), 2)
out = {"devices_seen": len(jax.devices())}

def run(n):
    return make_run(apply_overrides(ViaPointConfig(), sets + [f"train.devices={n}"]), demo, True)

def leaves(tree):
    return [np.asarray(x, np.float64).ravel().tolist() for x in jax.tree_util.tree_leaves(tree)]

results = {}
for n in (1, 4):
    r = run(n)
    states = r.init(keys)[0]
    shardings = r.chunk.lower(states).compile().input_shardings
    out[f"chunk_devices_{n}"] = len(jax.tree_util.tree_leaves(shardings)[0].device_set)
    states, first = r.chunk(states)
    if n == 4:  # saved on 4 devices, resumed on 2
        folder = tempfile.mkdtemp() + "/ckpt"
        checkpoint.save(folder, 1, states)
        r2 = run(2)
        template = r2.init(keys)[0]
        states = checkpoint.restore(folder, template)
        out["resumed_devices"] = len(jax.tree_util.tree_leaves(
            r2.chunk.lower(states).compile().input_shardings)[0].device_set)
        states, second = r2.chunk(states)
    else:
        states, second = r.chunk(states)
    results[n] = {"first": leaves(first), "second": leaves(second),
                  "actor": leaves(states.agent.sub.actor), "meta": leaves(states.agent.meta.actor)}
out["results"] = results
from hdmpjax.training.blackbox import make_blackbox
from hdmpjax.training.blackbox_config import PickPlaceBlackBoxConfig
from hdmpjax.training.pickplace_config import demonstration
search = ["physics=False", "blackbox.method=cmaes", "blackbox.num_basis=4", "seeds=2",
          "train.num_envs=4", "train.iterations=1", "train.iterations_per_chunk=1"]
for n in (1, 4):  # CMA-ES's candidates over the devices
    cfg = apply_overrides(PickPlaceBlackBoxConfig(), search + [f"train.devices={n}"])
    bb = make_blackbox(cfg, demonstration(cfg))
    states = bb.init(keys)[0]
    shardings = bb.chunk.lower(states).compile().input_shardings
    out[f"search_devices_{n}"] = len(jax.tree_util.tree_leaves(shardings)[0].device_set)
    out[f"search_{n}"] = leaves(bb.chunk(states))
for bad in (["train.num_envs=6", "train.devices=4"], ["train.devices=8"]):
    try:
        make_run(apply_overrides(ViaPointConfig(), sets + bad), demo, True)
        out.setdefault("errors", []).append(None)
    except ConfigError as err:
        out.setdefault("errors", []).append(str(err))
from hdmpjax.training.devices import episode_mesh
out["auto"] = {str(n): (m := episode_mesh(0, n)) and m.size or 1 for n in (8, 6, 5, 2)}
print("RESULT " + json.dumps(out))
"""


@pytest.fixture(scope="module")
def four_devices():
    env = {**os.environ, "JAX_PLATFORMS": "cpu",
           "XLA_FLAGS": "--xla_force_host_platform_device_count=4"}  # fmt: skip
    done = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(SETS)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    line = [x for x in done.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT ") :])


def close(a, b, rtol=1e-4, atol=1e-5):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(x, y, rtol=rtol, atol=atol)


def test_a_chunk_on_four_devices_is_the_one_device_chunk(four_devices):
    assert four_devices["devices_seen"] == 4
    assert four_devices["chunk_devices_1"] == 1 and four_devices["chunk_devices_4"] == 4
    one, four = four_devices["results"]["1"], four_devices["results"]["4"]
    close(one["first"], four["first"])  # every metric of the first chunk, both seeds


def test_a_search_iteration_on_four_devices_is_the_one_device_iteration(four_devices):
    assert four_devices["search_devices_1"] == 1 and four_devices["search_devices_4"] == 4
    close(four_devices["search_1"], four_devices["search_4"])  # CMA-ES state and metrics


def test_a_carry_saved_on_four_devices_resumes_on_two(four_devices):
    assert four_devices["resumed_devices"] == 2
    one, resumed = four_devices["results"]["1"], four_devices["results"]["4"]
    close(one["second"], resumed["second"])
    close(one["actor"], resumed["actor"])
    close(one["meta"], resumed["meta"])


def test_a_batch_that_does_not_divide_or_too_many_devices_is_refused(four_devices):
    uneven, too_many = four_devices["errors"]
    assert uneven and "train.num_envs=6 does not divide among 4 devices" in uneven
    assert too_many and "train.devices=8, but this process sees 4 device(s)" in too_many


def test_the_default_takes_the_most_devices_that_divide_the_batch(four_devices):
    assert four_devices["auto"] == {"8": 4, "6": 3, "5": 1, "2": 2}


def test_devices_on_this_process():
    assert devices.episode_mesh(0, 5) is None  # one CPU device here: no mesh, no shard_map
    assert devices.episode_mesh(1, 5) is None
    with pytest.raises(ConfigError, match="train.devices=2, but this process sees 1 device"):
        devices.episode_mesh(2, 4)
    with pytest.raises(ConfigError, match="train.devices must be >= 0"):
        apply_overrides(ViaPointConfig(), ["train.devices=-1"])


def test_the_cli_trains_on_four_devices_resumes_on_two_and_refuses_an_uneven_batch(tmp_path):
    env = {**os.environ, "JAX_PLATFORMS": "cpu",
           "XLA_FLAGS": "--xla_force_host_platform_device_count=4"}  # fmt: skip
    sets = [a for s in SETS if not s.startswith("train.iterations=") for a in ("--set", s)]

    def train(*args):
        command = [sys.executable, "-m", "hdmpjax", "train", *args]
        return subprocess.run(
            command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600, check=False
        )

    run = tmp_path / "run"
    first = train("viapoint", "--out", str(run), *sets, "--set", "train.iterations=1")
    assert first.returncode == 0, first.stderr[-2000:]
    assert "[hrl] each iteration's episodes spread over 4 devices" in first.stdout
    assert (run / "summary.json").exists()  # the evaluation after training, on one device
    more = ("--set", "train.iterations=2", "--set", "train.devices=2")
    resumed = train("--resume", str(run), *more)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "[flat] each iteration's episodes spread over 2 devices" in resumed.stdout
    rows = (run / "metrics.csv").read_text().splitlines()
    assert sorted({r.split(",")[0] for r in rows[1:]}) == ["0", "1"]  # both iterations logged
    uneven = ("--set", "train.num_envs=6", "--set", "train.devices=4")
    uneven = train("viapoint", "--out", str(tmp_path / "uneven"), *uneven)
    assert uneven.returncode == 1
    assert "error: train.num_envs=6 does not divide among 4 devices" in uneven.stderr
    assert not (tmp_path / "uneven").exists()  # refused before the run directory is written
