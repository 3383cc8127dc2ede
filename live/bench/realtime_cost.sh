#!/usr/bin/env bash
# The cost of qcar-live to a 1 kHz real-time run (docs/live.md, "Cost to the
# loop"): ROUNDS rounds of three runs of the default scenario - without
# qcar-live, with qcar-live and no client, with qcar-live serving a Foxglove
# client that keeps up (live/interop/live_client.mjs, from the build tree's
# npm folder: run ctest -R live_interop_npm_ci once first) and one that reads
# nothing (stall_client.py) - and one line per run: late and missing
# commands, round trip p50/p99 [us].
#   live/bench/realtime_cost.sh [BUILD_DIR] [DURATION_S] [ROUNDS]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="$(cd "${1:-$here/../../build}" && pwd)"
dur="${2:-10}"
rounds="${3:-3}"
out="$(mktemp -d /tmp/qcar-live-cost-XXXXXX)"
domain=$((100 + $$ % 90))
for r in $(seq "$rounds"); do
  for mode in none idle clients; do
    lp=""
    if [ "$mode" != none ]; then
      "$build/bin/qcar-live" --domain "$domain" --port 0 > "$out/live-$mode-$r.log" 2>&1 &
      lp=$!
      for _ in $(seq 100); do grep -q ready "$out/live-$mode-$r.log" && break; sleep 0.1; done
      port=$(grep -o 'http://127.0.0.1:[0-9]*' "$out/live-$mode-$r.log" | grep -o '[0-9]*$')
    fi
    if [ "$mode" = clients ]; then
      (cd "$build/live/interop/npm" && node live_client.mjs --url "ws://127.0.0.1:$port" --timeout 300 --out "$out/client-$r.json") &
      cp=$!
      python3 "$here/stall_client.py" "$port" $((dur + 8)) &
      sp=$!
      sleep 1
    fi
    "$build/bin/qcar" run --realtime --domain "$domain" --duration "$dur" --out "$out/run-$mode-$r" --quiet > "$out/run-$mode-$r.log" 2>&1
    if [ -n "$lp" ]; then kill -TERM "$lp"; wait "$lp" || true; fi
    if [ "$mode" = clients ]; then wait "$cp" || true; kill "$sp" 2>/dev/null || true; wait "$sp" 2>/dev/null || true; fi
    python3 -c "
import json; j=json.load(open('$out/run-$mode-$r/summary.json'))['plant']; rt=j.get('round_trip_us',{})
print('$mode round $r: periods', j['periods'], 'late', j['late_commands'], 'missing', j['missing_commands'],
      'round trip p50', rt.get('p50'), 'p99', rt.get('p99'), 'us')"
  done
done
echo "runs in $out"
