#!/usr/bin/env bash
# Realtime benchmark of the process graph: runs the oscillatory
# graph with the realtime clock at each rate (default 200 and 1000 Hz) and
# prints frames without a twist, capture-to-twist latency and the per-hop
# latencies (p50/p99, ms), then the transport baseline for each hop's payload
# measured in the same run on the same configuration: ddsperf's one-way latency
# (half the round trip) over UDP, both with its default listener (delivery in
# Cyclone's receive thread) and with a waitset (the application thread woken,
# as the nodes are: the like-for-like baseline), and each hop's p50 as a ratio
# of the waitset baseline.
#   bash deploy/bench-realtime.sh [RATE_HZ...]      (env: CANCEL_S=10 LEARN_S=5 DOMAIN=150 WINDOW_PX=0
#                                                     VARIANTS=plain RUNS=1 POINTS=4)
# VARIANTS: a space-separated list of variants run alternately, each "plain" or
# tokens joined by "+":
#   secured  DDS Security (nrmc-launch --security: credentials generated per run,
#            everything authenticated and encrypted; docs/design.md, "Security")
#   rt       SCHED_FIFO priorities of the loops (docs/design.md, "Real-time scheduling";
#            each node's DDS threads run one above its loop), higher downstream so a
#            frame in flight finishes before new work starts: camera-sim 81,
#            feature-tracker 82, predictor 83, servo-controller 84 (the learner stays on
#            the normal scheduler); ddsperf runs at 84 too. Root only.
#   shm      the image over shared memory (nrmc-launch --shared-memory; docs/design.md,
#            "Shared memory"); its hop's baseline is then nrmc-bench-image-hop
#            --shared-memory (ddsperf cannot use shared memory in 0.10.2)
#   pin      each process pinned to a CPU: camera-sim and servo-controller on CPU 0,
#            feature-tracker, predictor and manifold-learner on CPU 1 (2-core layout;
#            CPU n modulo the machine's count)
#   awake    the four loop nodes keep their CPUs awake (scheduling.keep_awake: a SCHED_IDLE
#            spinner per CPU, so an idle vCPU never halts; docs/design.md, "Real-time scheduling")
# e.g. VARIANTS="plain rt rt+pin". SECURITY=on|both (the old switch) means
# VARIANTS=secured | "plain secured". RUNS=N repeats each variant and prints the
# medians over the runs of the per-hop p50/p99 and of the discovery time:
# launcher "started camera-sim" to camera-sim's "graph ready" (every component
# started, discovered, matched and READY; with security the handshakes too),
# minus the run's start_settle_s.
set -euo pipefail
cd "$(dirname "$0")/.."
rates=("$@")
[ ${#rates[@]} -eq 0 ] && rates=(200 1000)
learn_s=${LEARN_S:-5}
cancel_s=${CANCEL_S:-10}
domain=${DOMAIN:-150}
[ -x build/bin/nrmc-launch ] || bash deploy/build.sh >/dev/null
export CYCLONEDDS_URI="file://$PWD/deploy/cyclonedds-loopback.xml"
out=out/bench-realtime
mkdir -p "$out"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(uname -r)"
echo "cyclone: $(dpkg-query -W -f='${Version}' cyclonedds-dev 2>/dev/null), config $CYCLONEDDS_URI"

# ddsperf_oneway DOMAIN RATE SIZE SECONDS -> "p50 p99" (us): the same measurement as deploy/ddsperf.sh.
source deploy/ddsperf.sh

window=${WINDOW_PX:-0}
case ${SECURITY:-} in '') read -r -a modes <<<"${VARIANTS:-plain}" ;; off) modes=(plain) ;; on) modes=(secured) ;;
  both) modes=(plain secured) ;; *) echo "bench-realtime: SECURITY must be off, on or both" >&2; exit 2 ;; esac
ncpu=$(nproc)
for mode in "${modes[@]}"; do
  for token in ${mode//+/ }; do
    case $token in plain|secured|pin|shm|awake) ;;
      rt) [ "$(id -u)" -eq 0 ] || { echo "bench-realtime: variant $mode needs root (SCHED_FIFO)" >&2; exit 2; } ;;
      *) echo "bench-realtime: unknown variant token '$token' in '$mode' (plain, secured, rt, pin, shm, awake)" >&2; exit 2 ;;
    esac
  done
done
has() { [[ "+$1+" == *"+$2+"* ]]; }
# variant_compose MODE IN OUT: the compose file with the variant's scheduling.
variant_compose() {
  local mode=$1 in=$2 out=$3 args=()
  declare -A prio=([camera-sim]=81 [feature-tracker]=82 [predictor]=83 [servo-controller]=84 [manifold-learner]=0)
  declare -A cpu=([camera-sim]=0 [servo-controller]=0 [feature-tracker]=1 [predictor]=1 [manifold-learner]=1)
  cp "$in" "$out"
  for c in "${!prio[@]}"; do
    local sched=""
    has "$mode" rt && [ "${prio[$c]}" -gt 0 ] && sched+="rt_priority: ${prio[$c]} "
    has "$mode" pin && sched+="cpus: $(( ${cpu[$c]} % ncpu )) "
    has "$mode" awake && [ "${prio[$c]}" -gt 0 ] && sched+="keep_awake: true "
    [ -n "$sched" ] && sed -i "s/^component { name: \"$c\"/component { name: \"$c\" scheduling { $sched}/" "$out"
  done
  return 0
}
runs=${RUNS:-1}

# median of the numbers on stdin
median() { sort -g | awk '{v[NR]=$1} END {if (NR==0) print "n/a"; else if (NR%2) printf "%.4g\n", v[(NR+1)/2]; else printf "%.4g\n", (v[NR/2]+v[NR/2+1])/2}'; }
# hop_ratio HOP_P50_MS BASELINE_P50_US -> the hop's p50 over the baseline's ("n/a" without both)
hop_ratio() { awk -v h="$1" -v w="$2" 'BEGIN { if (h != "n/a" && w + 0 > 0) printf "%.2f", h * 1000 / w; else print "n/a" }'; }
# hop_field JSON HOP FIELD -> the number (in the summary's latency_ms section)
hop_field() { awk -v hop="\"$2\"" -v f="\"$3\":" '$1=="\"latency_ms\":" {in_lat=1} in_lat && $1==hop":" {in_hop=1} in_hop && $1==f {gsub(",","",$2); print $2; exit}' "$1"; }
hops=(camera_to_tracker tracker tracker_to_predictor predictor predictor_to_servo tracker_to_servo servo servo_to_camera capture_to_twist)

for rate in "${rates[@]}"; do
  compose="$out/oscillatory-${rate}hz.pbtxt"
  sed -e "s/clock: LOCKSTEP/clock: REALTIME/" -e "s/rate_hz: 100/rate_hz: $rate/" \
      -e "s/learn_seconds: 10/learn_seconds: $learn_s/" -e "s/cancel_seconds: 20/cancel_seconds: $cancel_s/" \
      -e "s/name: \"oscillatory\"/name: \"bench-${rate}hz\"/" compose/oscillatory.pbtxt > "$compose"
  # POINTS: the object's number of points (blobs), camera_sim.object.num_points.
  # Every run writes its per-frame trace (frames.csv in the run's directory: where each dropped frame was lost).
  sed -i 's/^camera_sim {/camera_sim {\n  frame_trace_path: "frames.csv"/' "$compose"
  [ -n "${POINTS:-}" ] && sed -i "s/^camera_sim {/camera_sim {\n  object { num_points: $POINTS }/" "$compose"
  # WINDOW_PX > 0: the tracker detects in windows around the features (detect.window_px).
  [ "$window" -gt 0 ] && printf 'feature_tracker { detect { window_px: %d } }\n' "$window" >> "$compose"
  for i in $(seq 1 "$runs"); do
    for mode in "${modes[@]}"; do
      run="$out/run-${rate}hz-$mode-$i"
      rm -rf "$run"
      echo
      echo "== realtime ${rate} Hz, variant $mode, run $i of $runs: learn ${learn_s} s, cancel ${cancel_s} s, detection window ${window} px (0: whole image), ${POINTS:-4} points =="
      flags=()
      has "$mode" secured && flags+=(--security)
      has "$mode" shm && flags+=(--shared-memory)
      variant_compose "$mode" "$compose" "$run.pbtxt"
      # Each output line stamped with the wall time (for the discovery time).
      if ! build/bin/nrmc-launch "$run.pbtxt" --domain "$domain" --out "$run" "${flags[@]}" 2>&1 |
          while IFS= read -r line; do printf '%s %s\n' "$(date +%s.%N)" "$line"; done >"$run.log" ||
          [ ! -s "$run/summary.json" ]; then
        echo "run failed; see $run.log"; tail -5 "$run.log"; continue
      fi
      grep -E "rho =|clock realtime" "$run/summary.txt"
      grep -E "^    [a-z_]+ +p50" "$run/summary.txt"
      frames=$(grep -o '"cancel_frames": [0-9]*' "$run/summary.json" | grep -o '[0-9]*$')
      dropped=$(grep -o '"frames_dropped": [0-9.e+]*' "$run/summary.json" | grep -o '[0-9.e+]*$')
      echo "  frames dropped (their twist never came): $dropped of $frames cancelling frames"
      rho_db=$(grep -o '"ratio_db": [-0-9.e+]*' "$run/summary.json" | grep -o '[-0-9.e+]*$')
      echo "$rho_db" >>"$out/rho-${rate}hz-$mode.txt.$$"
      # The same run in lockstep from the same first cancelling frame (in process): rho depends on
      # where in the cycle cancelling starts (s_d is that frame's appearance), and a realtime run
      # starts when the model reaches camera-sim (frames.csv: its first cancelling frame).
      first_cancel=$(awk -F, '$2 == "cancelling" { print $1; exit }' "$run/frames.csv" 2>/dev/null || true)
      if [ -n "$first_cancel" ]; then
        sed "s/learn_seconds: $learn_s\b/learn_seconds: $(awk -v f="$first_cancel" -v r="$rate" 'BEGIN { printf "%.6f", f / r }')/" \
          "$run.pbtxt" >"$run-lockstep.pbtxt"
        same_db=$(build/bin/nrmc-simulate --compose "$run-lockstep.pbtxt" --json "$run-lockstep.json" >/dev/null 2>&1 &&
          grep -o '"ratio_db": [-0-9.e+]*' "$run-lockstep.json" | grep -o '[-0-9.e+]*$' || echo n/a)
        echo "  rho $rho_db dB; the same run in lockstep from its first cancelling frame $first_cancel: $same_db dB"
        [ "$same_db" != n/a ] && awk -v a="$rho_db" -v b="$same_db" 'BEGIN { printf "%+.2f\n", a - b }' >>"$out/samestart-${rate}hz-$mode.txt.$$"
      fi
      awk -v d="$dropped" -v f="$frames" 'BEGIN { if (f > 0) printf "%.4f\n", 100 * d / f }' >>"$out/dropped-${rate}hz-$mode.txt.$$"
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
  printf "    %-22s" "hop"; for mode in "${modes[@]}"; do printf "  %-22s" "$mode p50 / p99"; done; echo
  for hop in "${hops[@]}"; do
    printf "    %-22s" "$hop"
    for mode in "${modes[@]}"; do
      f="$out/hops-${rate}hz-$mode-$hop.txt.$$"
      printf "  %9s / %-10s" "$(cut -s -d' ' -f1 "$f" 2>/dev/null | median)" "$(cut -s -d' ' -f2 "$f" 2>/dev/null | median)"
    done
    echo
  done
  printf "    %-22s" "discovery"
  for mode in "${modes[@]}"; do printf "  %-22s" "$(cat "$out/discovery-${rate}hz-$mode.txt.$$" 2>/dev/null | median)"; done
  echo
  printf "    %-22s" "% frames dropped"
  for mode in "${modes[@]}"; do printf "  %-22s" "$(cat "$out/dropped-${rate}hz-$mode.txt.$$" 2>/dev/null | median)"; done
  echo
  printf "    %-22s" "rho dB"
  for mode in "${modes[@]}"; do printf "  %-22s" "$(cat "$out/rho-${rate}hz-$mode.txt.$$" 2>/dev/null | median)"; done
  echo
  # The same compose file in lockstep, in process (the graph in lockstep gives the same digits:
  # GraphEqualsInProcessTest): the rho a realtime run should come within 1 dB of.
  lockstep_db=$(build/bin/nrmc-simulate --compose "$compose" --json "$out/lockstep-${rate}hz.json" >/dev/null 2>&1 &&
    grep -o '"ratio_db": [-0-9.e+]*' "$out/lockstep-${rate}hz.json" | grep -o '[-0-9.e+]*$' || echo n/a)
  printf "    %-22s" "rho dB - lockstep"
  for mode in "${modes[@]}"; do
    printf "  %-22s" "$(cat "$out/rho-${rate}hz-$mode.txt.$$" 2>/dev/null | median | awk -v l="$lockstep_db" '{ if (l == "n/a" || $1 == "n/a") print "n/a"; else printf "%+.2f", $1 - l }')"
  done
  echo "   (lockstep, in process: $lockstep_db dB)"
  printf "    %-22s" "rho dB - same start"
  for mode in "${modes[@]}"; do printf "  %-22s" "$(cat "$out/samestart-${rate}hz-$mode.txt.$$" 2>/dev/null | median)"; done
  echo "   (each run against the lockstep run from its own first cancelling frame)"
  # The transport baseline per variant (rt: ddsperf at the servo's priority too), and each
  # hop's p50 over the waitset baseline of its payload.
  for mode in "${modes[@]}"; do
    chrt=()
    has "$mode" rt && chrt=(chrt -f 84)
    # awake: the baselines with every CPU kept awake too (like for like).
    awake_pid=""
    if has "$mode" awake; then build/tests/nrmc-keep-awake 2>/dev/null & awake_pid=$!; fi
    echo "  transport baseline at ${rate} Hz, variant $mode, same configuration: ddsperf one-way (p50 / p99, us)"
    printf "    %-22s %8s   %-20s %-20s %s\n" "hop" "bytes" "listener" "waitset" "hop p50 / waitset p50"
    declare -A base50=()
    for spec in "camera_to_tracker:307400" "tracker_to_predictor:400" "predictor_to_servo:300" "tracker_to_servo:400" "servo_to_camera:200"; do
      hop=${spec%%:*}; size=${spec##*:}
      if [ "$hop" = tracker_to_servo ]; then
        # Not one transport hop: the servo's input time is the LATER of the frame's features
        # (straight from the tracker) and its prediction (servo_controller_node.cc), so this is
        # the path through the predictor. Its baseline: the two one-way waitset baselines plus
        # the predictor's own p50 in this run.
        pred50=$(cut -s -d' ' -f1 "$out/hops-${rate}hz-$mode-predictor.txt.$$" 2>/dev/null | median)
        w50=$(awk -v a="${base50[tracker_to_predictor]:-}" -v b="${base50[predictor_to_servo]:-}" -v p="$pred50" \
          'BEGIN { if (a + 0 > 0 && b + 0 > 0 && p != "n/a") printf "%.3f", a + b + p * 1000; else print "n/a" }')
        hop50=$(cut -s -d' ' -f1 "$out/hops-${rate}hz-$mode-$hop.txt.$$" 2>/dev/null | median)
        printf "    %-22s %8s   %-20s %7s / %-10s %s  (via the predictor: both one-way baselines + predictor p50)\n" \
          "$hop" "path" "n/a" "$w50" "n/a" "$(hop_ratio "$hop50" "$w50")"
        continue
      fi
      if [ "$hop" = camera_to_tracker ] && has "$mode" shm; then
        # The fixed-size image over iceoryx, the project's own ping-pong (same payload, loans).
        read -r w50 w99 <<<"$("${chrt[@]}" build/tests/nrmc-bench-image-hop --seconds 6 --rate "$rate" --shared-memory \
          --domain "$((domain + 1))" 2>/dev/null | tail -1)"
        hop50=$(cut -s -d' ' -f1 "$out/hops-${rate}hz-$mode-$hop.txt.$$" 2>/dev/null | median)
        ratio=$(hop_ratio "$hop50" "${w50:-}")
        printf "    %-22s %8s   %-20s %7s / %-10s %s  (shared memory: nrmc-bench-image-hop)\n" "$hop" "image" "n/a" "${w50:-n/a}" "${w99:-n/a}" "$ratio"
        continue
      fi
      read -r l50 l99 <<<"$(DDSPERF_PREFIX="${chrt[*]}" DDSPERF_TRIGGER=listener ddsperf_oneway "$((domain + 1))" "$rate" "$size" 6)"
      read -r w50 w99 <<<"$(DDSPERF_PREFIX="${chrt[*]}" DDSPERF_TRIGGER=waitset ddsperf_oneway "$((domain + 1))" "$rate" "$size" 6)"
      base50[$hop]=${w50:-}
      hop50=$(cut -s -d' ' -f1 "$out/hops-${rate}hz-$mode-$hop.txt.$$" 2>/dev/null | median)
      ratio=$(hop_ratio "$hop50" "${w50:-}")
      printf "    %-22s %8s   %7s / %-10s %7s / %-10s %s\n" "$hop" "$size" "${l50:-n/a}" "${l99:-n/a}" "${w50:-n/a}" "${w99:-n/a}" "$ratio"
    done
    [ -n "$awake_pid" ] && { kill "$awake_pid"; wait "$awake_pid" 2>/dev/null || true; }
  done
  rm -f "$out"/*.txt.$$
done
