#!/usr/bin/env bash
# Downloads into .whl/ the wheels that hdmpjax needs and the GPU machine's image lacks (it has
# jax, flax, optax, chex, orbax and matplotlib): mujoco and mujoco-mjx of one release (pinned in
# pyproject.toml), tensorboardX with its protobuf (the run's event files), evosax with its dotmap
# (the CMA-ES baseline), and glfw, pyopengl, trimesh, websockets (imported by mujoco-mjx's
# modules). cp312 manylinux wheels, no dependencies resolved: the image's own jax stays.
# experiments/gpu_run.sh installs them with --no-deps and checks that each imports.
# Usage: bash experiments/pack_wheels.sh   (then carry .whl with every device call)
set -euo pipefail
cd "$(dirname "$0")/.."
rm -rf .whl && mkdir .whl
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
  --implementation cp --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 \
  --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 -d .whl \
  mujoco==3.17.0 mujoco-mjx==3.17.0 tensorboardX==2.6.5 protobuf evosax==0.3.2 dotmap \
  glfw pyopengl trimesh websockets
ls -l .whl && du -sh .whl
