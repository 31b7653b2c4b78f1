#!/usr/bin/env bash
# Realtime benchmark of the process graph: runs the oscillatory
# graph with the realtime clock at each rate (default 200 and 1000 Hz) and
# prints frames without a twist, capture-to-twist latency and the per-hop
# latencies (p50/p99, ms), then measures ddsperf's one-way latency (half the
# round trip) for the same payload sizes at the same rate, on the same Cyclone
# configuration (deploy/cyclonedds-loopback.xml) in the same run.
#   bash deploy/bench-realtime.sh [RATE_HZ...]      (env: CANCEL_S=10 LEARN_S=5 DOMAIN=150 WINDOW_PX=0)
set -euo pipefail
cd "$(dirname "$0")/.."
rates=("$@")
[ ${#rates[@]} -eq 0 ] && rates=(200 1000)
learn_s=${LEARN_S:-5}
cancel_s=${CANCEL_S:-10}
domain=${DOMAIN:-150}
[ -x build/components/launcher/nrmc-launch ] || bash deploy/build.sh >/dev/null
export CYCLONEDDS_URI="file://$PWD/deploy/cyclonedds-loopback.xml"
out=out/bench-realtime
mkdir -p "$out"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(uname -r)"
echo "cyclone: $(dpkg-query -W -f='${Version}' cyclonedds-dev 2>/dev/null), config $CYCLONEDDS_URI"

# ddsperf_oneway DOMAIN RATE SIZE SECONDS -> "p50 p99" (us): the same measurement as deploy/ddsperf.sh.
source deploy/ddsperf.sh

window=${WINDOW_PX:-0}
for rate in "${rates[@]}"; do
  compose="$out/oscillatory-${rate}hz.pbtxt"
  sed -e "s/clock: LOCKSTEP/clock: REALTIME/" -e "s/rate_hz: 100/rate_hz: $rate/" \
      -e "s/learn_seconds: 10/learn_seconds: $learn_s/" -e "s/cancel_seconds: 20/cancel_seconds: $cancel_s/" \
      -e "s/name: \"oscillatory\"/name: \"bench-${rate}hz\"/" compose/oscillatory.pbtxt > "$compose"
  # WINDOW_PX > 0: the tracker detects in windows around the features (detect.window_px).
  [ "$window" -gt 0 ] && printf 'feature_tracker { detect { window_px: %d } }\n' "$window" >> "$compose"
  run="$out/run-${rate}hz"
  rm -rf "$run"
  echo
  echo "== realtime ${rate} Hz: learn ${learn_s} s, cancel ${cancel_s} s, detection window ${window} px (0: whole image) =="
  if ! build/components/launcher/nrmc-launch "$compose" --domain "$domain" --out "$run" --quiet >"$run.log" 2>&1; then
    echo "run failed; see $run.log"; tail -5 "$run.log"; continue
  fi
  grep -E "rho =|clock realtime" "$run/summary.txt"
  grep -E "^    [a-z_]+ +p50" "$run/summary.txt"
  frames=$(grep -o '"cancel_frames": [0-9]*' "$run/summary.json" | grep -o '[0-9]*$')
  dropped=$(grep -o '"frames_dropped": [0-9.e+]*' "$run/summary.json" | grep -o '[0-9.e+]*$')
  echo "  frames dropped (their twist never came): $dropped of $frames cancelling frames"
  echo "  ddsperf one-way latency at ${rate} Hz, same configuration (p50 / p99, us):"
  for spec in "image:307400" "features:400" "prediction:300" "twist:200"; do
    name=${spec%%:*}; size=${spec##*:}
    read -r p50 p99 <<<"$(ddsperf_oneway "$((domain + 1))" "$rate" "$size" 8)"
    printf "    %-10s %7s B   p50 %8s   p99 %8s\n" "$name" "$size" "${p50:-n/a}" "${p99:-n/a}"
  done
done
