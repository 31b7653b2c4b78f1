#!/usr/bin/env bash
# Realtime benchmark of the process graph: runs the oscillatory
# graph with the realtime clock at each rate (default 200 and 1000 Hz) and
# prints frames without a twist, capture-to-twist latency and the per-hop
# latencies (p50/p99, ms), then measures ddsperf's one-way latency (half the
# round trip) for the same payload sizes at the same rate, on the same Cyclone
# configuration (deploy/cyclonedds-loopback.xml) in the same run.
#   bash deploy/bench-realtime.sh [RATE_HZ...]      (env: CANCEL_S=10 LEARN_S=5 DOMAIN=150 WINDOW_PX=0
#                                                     SECURITY=off RUNS=1)
# SECURITY=on runs the graph with DDS Security (nrmc-launch --security: credentials
# generated per run, everything authenticated and encrypted; docs/design.md,
# "Security"), SECURITY=both runs off and on alternately; RUNS=N repeats each
# and prints the medians over the runs of the per-hop p50/p99 and of the
# discovery time: launcher "started camera-sim" to camera-sim's "graph ready"
# (every component started, discovered, matched and READY; with security the
# handshakes too), minus the run's start_settle_s.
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
case ${SECURITY:-off} in off) modes=(off) ;; on) modes=(on) ;; both) modes=(off on) ;;
  *) echo "bench-realtime: SECURITY must be off, on or both" >&2; exit 2 ;; esac
runs=${RUNS:-1}

# median of the numbers on stdin
median() { sort -g | awk '{v[NR]=$1} END {if (NR==0) print "n/a"; else if (NR%2) printf "%.4g\n", v[(NR+1)/2]; else printf "%.4g\n", (v[NR/2]+v[NR/2+1])/2}'; }
# hop_field JSON HOP FIELD -> the number
hop_field() { awk -v hop="\"$2\"" -v f="\"$3\":" '$1==hop":" {in_hop=1} in_hop && $1==f {gsub(",","",$2); print $2; exit}' "$1"; }
hops=(camera_to_tracker tracker tracker_to_predictor predictor predictor_to_servo tracker_to_servo servo servo_to_camera capture_to_twist)

for rate in "${rates[@]}"; do
  compose="$out/oscillatory-${rate}hz.pbtxt"
  sed -e "s/clock: LOCKSTEP/clock: REALTIME/" -e "s/rate_hz: 100/rate_hz: $rate/" \
      -e "s/learn_seconds: 10/learn_seconds: $learn_s/" -e "s/cancel_seconds: 20/cancel_seconds: $cancel_s/" \
      -e "s/name: \"oscillatory\"/name: \"bench-${rate}hz\"/" compose/oscillatory.pbtxt > "$compose"
  # WINDOW_PX > 0: the tracker detects in windows around the features (detect.window_px).
  [ "$window" -gt 0 ] && printf 'feature_tracker { detect { window_px: %d } }\n' "$window" >> "$compose"
  for i in $(seq 1 "$runs"); do
    for mode in "${modes[@]}"; do
      run="$out/run-${rate}hz-security-$mode-$i"
      rm -rf "$run"
      echo
      echo "== realtime ${rate} Hz, security $mode, run $i of $runs: learn ${learn_s} s, cancel ${cancel_s} s, detection window ${window} px (0: whole image) =="
      flags=()
      [ "$mode" = on ] && flags=(--security)
      # Each output line stamped with the wall time (for the discovery time).
      if ! build/components/launcher/nrmc-launch "$compose" --domain "$domain" --out "$run" "${flags[@]}" 2>&1 |
          while IFS= read -r line; do printf '%s %s\n' "$(date +%s.%N)" "$line"; done >"$run.log" ||
          [ ! -s "$run/summary.json" ]; then
        echo "run failed; see $run.log"; tail -5 "$run.log"; continue
      fi
      grep -E "rho =|clock realtime" "$run/summary.txt"
      grep -E "^    [a-z_]+ +p50" "$run/summary.txt"
      frames=$(grep -o '"cancel_frames": [0-9]*' "$run/summary.json" | grep -o '[0-9]*$')
      dropped=$(grep -o '"frames_dropped": [0-9.e+]*' "$run/summary.json" | grep -o '[0-9.e+]*$')
      echo "  frames dropped (their twist never came): $dropped of $frames cancelling frames"
      settle=$(grep -o 'start_settle_s: [0-9.]*' "$run/camera-sim.pbtxt" | grep -o '[0-9.]*$' || true)
      discovery=$(awk -v settle="${settle:-0.3}" '/launcher: started camera-sim/ && !s {s=$1} /camera-sim: graph ready/ && !r {r=$1} END {if (s && r) printf "%.3f", r-s-settle}' "$run.log")
      echo "  discovery (camera-sim started -> graph ready, minus start_settle_s): ${discovery:-n/a} s"
      echo "$discovery" >>"$out/discovery-${rate}hz-$mode.txt.$$"
      for hop in "${hops[@]}"; do
        echo "$(hop_field "$run/summary.json" "$hop" p50) $(hop_field "$run/summary.json" "$hop" p99)" >>"$out/hops-${rate}hz-$mode-$hop.txt.$$"
      done
    done
  done
  echo
  echo "  medians over the completed runs of $runs at ${rate} Hz (ms; discovery s):"
  printf "    %-22s" "completed runs"
  for mode in "${modes[@]}"; do printf "  %-22s" "$(cat "$out/discovery-${rate}hz-$mode.txt.$$" 2>/dev/null | grep -c . || true)"; done
  echo
  printf "    %-22s" "hop"; for mode in "${modes[@]}"; do printf "  %-22s" "security $mode p50 / p99"; done; echo
  for hop in "${hops[@]}"; do
    printf "    %-22s" "$hop"
    for mode in "${modes[@]}"; do
      f="$out/hops-${rate}hz-$mode-$hop.txt.$$"
      printf "  %9s / %-10s" "$(cut -d' ' -f1 "$f" | median)" "$(cut -d' ' -f2 "$f" | median)"
    done
    echo
  done
  printf "    %-22s" "discovery"
  for mode in "${modes[@]}"; do printf "  %-22s" "$(median <"$out/discovery-${rate}hz-$mode.txt.$$")"; done
  echo
  rm -f "$out"/*.txt.$$
  echo "  ddsperf one-way latency at ${rate} Hz, same configuration (p50 / p99, us):"
  for spec in "image:307400" "features:400" "prediction:300" "twist:200"; do
    name=${spec%%:*}; size=${spec##*:}
    read -r p50 p99 <<<"$(ddsperf_oneway "$((domain + 1))" "$rate" "$size" 8)"
    printf "    %-10s %7s B   p50 %8s   p99 %8s\n" "$name" "$size" "${p50:-n/a}" "${p99:-n/a}"
  done
done
