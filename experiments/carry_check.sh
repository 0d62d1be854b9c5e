#!/usr/bin/env bash
# What one device call sends: the tracked and untracked-not-ignored files plus the carried
# paths named as arguments, against the call's 64 MiB. Exits 1 (naming the excess) when over.
# Usage: bash experiments/carry_check.sh .whl .warp/part-aa .warp/SHA256SUMS
set -euo pipefail
cd "$(dirname "$0")/.."
tree=$( { git ls-files -z; git ls-files -z --others --exclude-standard; } | xargs -0 -r stat -c %s | awk '{s += $1} END {print s + 0}')
carried=$( [ $# -gt 0 ] && du -scb "$@" | tail -1 | cut -f1 || echo 0)
limit=$((64 * 1048576))
total=$((tree + carried))
echo "working tree ${tree} B + carried ${carried} B = ${total} B of ${limit} B"
[ "$total" -le "$limit" ] || { echo "over by $((total - limit)) B: carry less" >&2; exit 1; }
