#!/usr/bin/env bash
# Soak: run the README's test command N times on a clean build and print
# every failure of every run.
#
#   tests/soak.sh N [--keep]
#
# A fresh clone of HEAD is made in a temporary directory (the working tree's
# uncommitted changes are not in it), so the first run builds from nothing
# (the compiler cache may help) and every later run tests the same build.
# Each run's ctest output is kept in soak-logs/run-K.log beside the clone.
# The summary gives per run the failed tests and the wall time; the exit
# code is the number of runs that failed (0: every run passed).
set -euo pipefail
n=${1:?usage: tests/soak.sh N [--keep]}
keep=${2:-}
[[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "soak.sh: N must be a positive integer, got '$n'" >&2; exit 2; }
[[ -z "$keep" || "$keep" == --keep ]] || { echo "soak.sh: unknown option '$keep' (only --keep)" >&2; exit 2; }
src=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
work=$(mktemp -d /tmp/qcar-soak.XXXXXX)
logs="$work/soak-logs"
mkdir -p "$logs"
git clone -q "$src" "$work/qcar"
echo "soak: $n runs of the README's test command at $(git -C "$work/qcar" rev-parse --short HEAD) in $work/qcar"
failed_runs=0
total_start=$(date +%s)
for k in $(seq 1 "$n"); do
  start=$(date +%s)
  if (cd "$work/qcar" && ./build.sh && ctest --preset release -j2) >"$logs/run-$k.log" 2>&1; then
    status=passed
  else
    status=FAILED
    failed_runs=$((failed_runs + 1))
  fi
  secs=$(( $(date +%s) - start ))
  summary=$(grep -E '^[0-9]+% tests passed' "$logs/run-$k.log" || echo "no ctest summary (the build failed?)")
  echo "run $k/$n: $status in ${secs} s: $summary"
  # ctest lists every failure as "<tab><number> - <name> (<why>)".
  grep -E '^[[:space:]]+[0-9]+ - .+ \(' "$logs/run-$k.log" | sed 's/^[[:space:]]*/    failed: /' || true
done
echo "soak: $((n - failed_runs)) of $n runs passed in $(( $(date +%s) - total_start )) s; logs in $logs"
[[ "$keep" == --keep ]] || rm -rf "$work/qcar"
exit "$failed_runs"
