#!/usr/bin/env bash
# nrmc-bridge's added latency (BENCHMARKS.md, "Live bridge"): a realtime run
# (compose/oscillatory-realtime.pbtxt, 100 Hz, 30 s) with nrmc-bridge and two
# Foxglove clients (tests/bench/bridge_latency.js): one subscribed to the twist,
# one to the twist and the 640 x 480 image. Each prints servo -> bridge and
# bridge -> client percentiles of the twist. Domain 74, loopback only.
#   bash deploy/bench-bridge.sh [BUILD_DIR]
set -euo pipefail
src="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$src/build}"
bash "$src/deploy/npm-judge.sh" "$build/npm-judge" >/dev/null
out="$(mktemp -d)"
trap 'kill "$bridge" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$out"' EXIT
"$build/bin/nrmc-bridge" --domain 74 --listen 127.0.0.1:0 >"$out/bridge.log" 2>&1 &
bridge=$!
for _ in $(seq 100); do grep -q "serving domain" "$out/bridge.log" && break; sleep 0.1; done
url="$(grep -o 'ws://127.0.0.1:[0-9]*' "$out/bridge.log")"
export NODE_PATH="$build/npm-judge/node_modules"
node "$src/tests/bench/bridge_latency.js" "$url" 40 >"$out/twist.txt" &
a=$!
node "$src/tests/bench/bridge_latency.js" "$url" 40 --image >"$out/image.txt" &
b=$!
sleep 1
OPENBLAS_NUM_THREADS=1 "$build/bin/nrmc-launch" "$src/compose/oscillatory-realtime.pbtxt" --domain 74 \
  --out "$out/run" --timeout 120 --quiet >"$out/launch.log" 2>&1 || { tail -20 "$out/launch.log"; exit 1; }
wait "$a" "$b"
cat "$out/twist.txt" "$out/image.txt"
grep "client .* gone" "$out/bridge.log" || true
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
