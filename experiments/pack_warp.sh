#!/usr/bin/env bash
# Packs MJX-Warp's one extra dependency, warp-lang 1.18.0 (the pin of mujoco-mjx 3.17.0's `warp`
# extra), for the GPU machine: its 149 MB wheel is over one device call's 64 MiB carry, so its
# files (less examples/ and tests/) go into an xz tarball split into 25 MB parts under .warp/,
# which travel over consecutive calls to one warm machine (an ignored path a call does not carry
# stays there). experiments/gpu_run.sh unpacks them when every part listed in .warp/SHA256SUMS
# is there. Usage: bash experiments/pack_warp.sh
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
  --implementation cp --platform manylinux_2_28_x86_64 -d "$tmp" warp-lang==1.18.0
mkdir "$tmp/site" && (cd "$tmp/site" && python3 -m zipfile -e "$tmp"/warp_lang-*.whl .)
rm -rf "$tmp/site/warp/examples" "$tmp/site/warp/tests"
rm -rf .warp && mkdir .warp
tar -C "$tmp/site" -cf - . | xz -T0 -9 | split -b 25M - .warp/part-
(cd .warp && sha256sum part-* > SHA256SUMS)
rm -rf "$tmp"
ls -l .warp
