#!/usr/bin/env bash
# Side by side in one run, as root:
#   * lockstep steps/s of the default scenario over shared memory (one host)
#     and across hosts (qcar run --hosts netns, UDP), alternated N times, medians;
#   * the real-time round trip across hosts against the bare ping-pong across
#     the same hosts (qcar latency --hosts netns --transport udp --rate 1000).
#   hosts/bench/across_hosts.sh [BUILD_DIR] [N]
set -euo pipefail
build="${1:-build}"
n="${2:-5}"
qcar="$build/bin/qcar"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
steps() {
  local out
  if ! out=$("$qcar" run "$@" --json 2>"$log"); then
    echo "across_hosts.sh: qcar run $* failed:" >&2; tail -n 20 "$log" >&2; exit 1
  fi
  python3 -c 'import json,sys; print(json.load(sys.stdin)["plant"]["steps_per_s"])' <<<"$out"
}
shm=(); hosts=()
for i in $(seq "$n"); do
  shm+=("$(steps)")
  hosts+=("$(steps --hosts netns)")
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END{print (NR%2)? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
printf 'lockstep default scenario, steps/s over %d runs each (alternated)\n' "$n"
printf '  shared memory (one host): median %.0f  [%s]\n' "$(median "${shm[@]}")" "$(printf '%.0f ' "${shm[@]}")"
printf '  across hosts (netns, UDP): median %.0f  [%s]\n' "$(median "${hosts[@]}")" "$(printf '%.0f ' "${hosts[@]}")"
echo "real time at 1 kHz across hosts (loop round trip vs bare ping-pong, same hosts):"
"$qcar" latency --hosts netns --transport udp --rate 1000 --samples 3000 --json 2>/dev/null | python3 -c '
import json,sys
j=json.load(sys.stdin)
for k in ("loop","ping_pong","udp_floor"):
    r=j[k]["rtt_us"]; print("  %-10s median %7.1f us  p99 %7.1f us  max %8.1f us" % (k, r["p50"], r.get("p99",0), r.get("max",0)))'
