#!/usr/bin/env bash
# Packs MJX-Warp's one extra dependency, warp-lang 1.18.0 (the pin of mujoco-mjx 3.17.0's `warp`
# extra), for the GPU machine: its 149 MB wheel is over one device call's 64 MiB carry, so its
# files (less examples/, tests/ and bin/warp-clang.so) go into an xz tarball (79 MB) split into
# two parts under .warp/, which travel over two consecutive calls to one warm machine (an
# ignored path a call does not carry stays there). warp-clang.so (69 MB) is Warp's LLVM, which
# only compiles kernels for the CPU device; CUDA kernels are compiled by the NVRTC inside
# warp.so, so the GPU needs no clang (WARP_CPU=1 keeps it, for a CPU machine without network).
# experiments/gpu_run.sh unpacks the parts when every one listed in .warp/SHA256SUMS is there.
# Usage: bash experiments/pack_warp.sh
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
  --implementation cp --platform manylinux_2_28_x86_64 -d "$tmp" warp-lang==1.18.0
mkdir "$tmp/site" && (cd "$tmp/site" && python3 -m zipfile -e "$tmp"/warp_lang-*.whl .)
rm -rf "$tmp/site/warp/examples" "$tmp/site/warp/tests"
[ "${WARP_CPU:-0}" = 1 ] || rm -f "$tmp/site/warp/bin/warp-clang.so"
rm -rf .warp && mkdir .warp
# Two parts: the first (22.5 MiB) fits one call beside .whl/ (37.1 MiB) and the working tree
# (4.0 MiB), the second (53.2 MiB) the next beside the tree and a Warp kernel cache of an earlier
# machine (.warp/warp_kernels.tar.xz, 6.4 MiB): each call's 64 MiB holds the tree and its carry
# (experiments/carry_check.sh says by how much).
tar -C "$tmp/site" -cf - . | xz -T0 -9 > "$tmp/warp.tar.xz"
first=$((45 * 524288))  # 22.5 MiB
head -c $first "$tmp/warp.tar.xz" > .warp/part-aa && tail -c +$((first + 1)) "$tmp/warp.tar.xz" > .warp/part-ab
(cd .warp && sha256sum part-* > SHA256SUMS)
rm -rf "$tmp"
ls -l .warp
