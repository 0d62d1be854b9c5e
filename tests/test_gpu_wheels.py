"""The GPU call's wheels cover every dependency its image lacks, at the versions pyproject pins.

The GPU machine's image ships jax, flax, optax, chex, orbax, numpy, scipy and matplotlib; every
other runtime dependency must travel as a wheel that ``experiments/pack_wheels.sh`` downloads,
and ``experiments/gpu_run.sh`` must import it before any part starts (a missing tensorboardX
once stopped a training call after 3 s, a missing evosax another after 16 s).
"""

import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
ON_IMAGE = {"jax", "flax", "optax", "chex", "orbax-checkpoint", "numpy", "scipy", "matplotlib"}
MODULE = {"mujoco": "mujoco", "mujoco-mjx": "mujoco.mjx", "tensorboardx": "tensorboardX",
          "evosax": "evosax"}  # fmt: skip


def requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return [Requirement(text) for text in project["dependencies"]]


def packed() -> dict[str, str | None]:
    """Distribution name (lower case) -> the version pack_wheels.sh pins (None: unpinned): the
    words after ``-d .whl`` of its ``pip download`` command, up to the command's end."""
    script = (ROOT / "experiments" / "pack_wheels.sh").read_text()
    command = script[script.index("pip download") :].replace("\\\n", " ").split("\n")[0]
    words = command.split("-d .whl", 1)[1].split()
    return {
        name.lower(): (version or None) for name, _, version in (w.partition("==") for w in words)
    }


def test_every_dependency_off_the_image_is_packed_at_its_pin():
    wheels = packed()
    for req in requirements():
        name = req.name.lower()
        if name in ON_IMAGE:
            continue
        assert name in wheels, f"{req.name} is not in experiments/pack_wheels.sh"
        version = wheels[name]
        assert version is not None, f"pack_wheels.sh does not pin {req.name}"
        assert req.specifier.contains(Version(version)), f"{req.name}=={version} against {req}"


def test_gpu_run_imports_every_packed_dependency_first():
    script = (ROOT / "experiments" / "gpu_run.sh").read_text()
    check = re.search(r'python3 -c "import ([^"]+)" 2>"\$OUT/imports.log"', script)
    assert check is not None, "gpu_run.sh has no import check"
    modules = {m.strip() for m in check.group(1).split(",")}
    assert script.index(check.group(0)) < script.index("run_part()")
    for req in requirements():
        if req.name.lower() not in ON_IMAGE:
            assert MODULE[req.name.lower()] in modules, f"gpu_run.sh does not import {req.name}"
