#!/usr/bin/env bash
# Jobs/s of `qcar campaign run` on the 200-job Monte Carlo (mc200.toml):
# 1 worker, N workers (N = cores), one process per job (--batch 1: what the
# start-up of a process costs), and the Slurm engine when SLURM_CONF is set
# (campaign/test/slurm_cluster.sh start DIR gives one). Each line: the
# summary's own timing (--json: wall_time_s, jobs_per_s).
#   campaign/bench/run_bench.sh [BUILD_DIR]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-$here/../../build}"
qcar="$build/bin/qcar"
out="$(mktemp -d /tmp/qcar-campaign-bench.XXXXXX)"
trap 'rm -rf "$out"' EXIT
cores="$(nproc)"
run() {  # run LABEL ARGS...
  local label="$1"; shift
  rm -rf "$out/$label"
  "$qcar" campaign run "$here/mc200.toml" --out "$out/$label" --quiet --json "$@" >"$out/$label.json"
  python3 - "$label" "$out/$label.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[2]))
print(f"{sys.argv[1]:<14} {s['ran']:>4} jobs  {s['wall_time_s']:7.2f} s  {s['jobs_per_s']:6.2f} jobs/s  "
      f"({s['workers']} workers/tasks, batch {s['batch']})")
PY
}
run local-1 --jobs 1
run "local-$cores" --jobs "$cores"
run "process-each" --jobs "$cores" --batch 1
if [[ -n "${SLURM_CONF:-}" ]]; then
  run slurm --engine slurm --per-task 1
  run slurm-10 --engine slurm --per-task 10
fi
cmp "$out/local-1/results.csv" "$out/local-$cores/results.csv" && echo "results.csv: 1 worker = $cores workers, byte for byte"
