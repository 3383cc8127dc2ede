#!/usr/bin/env bash
# Benchmark: side by side in one run, N
# alternating real-time runs at 1 kHz of
#   plant:  the default scenario against qcar-plant (the simulated rig node);
#   bridge: the same scenario through qcar-bridge + qcar-rig-emulator;
#   failover: qcar-plant with two controllers, the stronger SIGKILLed mid-run;
# prints, as JSON, the medians over the runs of the loop round trip at the
# rig node (measurement written -> answer received: p50, p99), the bridge's
# rig-measured round trip (frame out -> command frame in), missing commands,
# and the takeover gap (periods without an answer in time around the kill,
# and fallback periods).
#   bench/bridge_vs_plant.sh [BUILD_DIR] [N]
set -euo pipefail
build=${1:-build}
n=${2:-3}
qcar="$build/bin/qcar"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/plant.toml" <<TOML
[run]
timing = "realtime"
duration = 4
TOML
cat > "$tmp/bridge.toml" <<TOML
[run]
timing = "realtime"
duration = 4
[plant]
backend = "bridge"
[bridge]
rig = "emulator"
TOML
cat > "$tmp/failover.toml" <<TOML
[run]
timing = "realtime"
duration = 6
[[controller]]
law = "pa"
strength = 20
kill = 3
[[controller]]
law = "pa"
strength = 10
TOML
for i in $(seq 1 "$n"); do
  for case in plant bridge failover; do
    "$qcar" run "$tmp/$case.toml" --out "$tmp/$case-$i" --json "$tmp/$case-$i.json" --quiet > /dev/null 2> "$tmp/$case-$i.log" ||
      { echo "bridge_vs_plant.sh: $case run $i failed:" >&2; tail -n 20 "$tmp/$case-$i.log" >&2; exit 1; }
  done
done
python3 - "$tmp" "$n" <<'PY'
import json, sys, statistics, csv
tmp, n = sys.argv[1], int(sys.argv[2])
def med(xs): return statistics.median(xs) if xs else None
out = {"runs_per_case": n}
for case in ("plant", "bridge", "failover"):
    rs = [json.load(open(f"{tmp}/{case}-{i}.json")) for i in range(1, n + 1)]
    p = [r["plant"] for r in rs]
    c = {"rig_node_round_trip_us_p50": med([x["round_trip_us"]["p50"] for x in p if "round_trip_us" in x]),
         "rig_node_round_trip_us_p99": med([x["round_trip_us"]["p99"] for x in p if "round_trip_us" in x]),
         "missing_commands": med([x["missing_commands"] for x in p]),
         "fallback_periods": med([x["fallback_periods"] for x in p])}
    if case == "bridge":
        c["rig_round_trip_us_p50"] = med([x["link"]["rtt_p50_us"] for x in p])
        c["rig_round_trip_us_p99"] = med([x["link"]["rtt_p99_us"] for x in p])
        c["rig_jitter_us_p99"] = med([x["link"]["jitter_p99_us"] for x in p])
    if case == "failover":
        gaps = []
        for i in range(1, n + 1):
            rows = list(csv.DictReader(l for l in open(f"{tmp}/failover-{i}/signals.csv") if not l.startswith("#")))
            ctl = [float(r["controller"]) for r in rows]
            on = [float(r["on_time"]) for r in rows]
            last1 = max(k for k, v in enumerate(ctl) if v == 1.0)
            k = last1 + 1
            while k < len(ctl) and not (ctl[k] == 2.0 and on[k] == 1.0): k += 1
            gaps.append(k - last1 - 1)  # periods between the primary's last and the standby's first answer in time
        c["takeover_gap_periods"] = med(gaps)
        c["takeover_gap_ms"] = med(gaps)  # 1 kHz: one period is 1 ms
        c["takeover_gaps_all"] = gaps
    out[case] = c
print(json.dumps(out, indent=2))
PY
